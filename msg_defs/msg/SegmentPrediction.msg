# The predicted W_z of one segment at one or more speeds, as published by interaction_sim
# (TRANSIENT_LOCAL, so a monitor started later still receives it).

uint8 SOURCE_PAPER_MODEL=1
uint8 SOURCE_TABLE=2
uint8 SOURCE_SIMULATION=3
uint8 SOURCE_REFIT=4                    # a trc study refit of the paper model (refit.json)
uint8 SOURCE_BASELINE=5                 # a segment's fleet normal (trc fleet-baseline)

std_msgs/Header header
uint8 source                            # SOURCE_*
string model_version
string line
string segment_id
float64 chainage_start_m                # [m]
float64 chainage_end_m                  # [m]
float64[] speed_mps                     # increasing [m/s]
float64[] wz_mean                       # predicted W_z at each speed [1]
float64[] wz_std                        # spread over seeds [1]; 0 for the paper model
uint32[] seeds                          # seeds behind each value
bool extrapolated                       # outside the fitted range of the model
