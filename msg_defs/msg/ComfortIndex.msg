# One rolling window of carbody ride comfort, published every hop by comfort_monitor.
# W_z is Sperling's ride index, RMS form (Sadeghi et al. eq. 7): W_z = 4.42 a_w,rms^0.3, a in m/s^2.
# Never NaN or inf: a value that could not be computed is -1.0 (these quantities are never
# negative) with its valid flag false and the reason; chainage_m is 0.0 when unknown.

# Where the prediction came from (also used by SegmentComfort and SegmentPrediction).
uint8 SOURCE_NONE=0
uint8 SOURCE_PAPER_MODEL=1
uint8 SOURCE_TABLE=2
uint8 SOURCE_SIMULATION=3
uint8 SOURCE_REFIT=4                    # a trc study refit of the paper model (refit.json)
uint8 SOURCE_BASELINE=5                 # a segment's fleet normal (trc fleet-baseline)

std_msgs/Header header                  # stamp: end of the window; frame_id: the IMU frame
builtin_interfaces/Time window_start    # start of the window
float64 window_s                        # window length [s]

float64 wz_vertical                     # Sperling W_z, vertical [1]
bool valid_vertical
string reason_vertical                  # '' when valid; 'gap' when samples were missing
float64 cc_vertical_mps2                # EN 12299 C_c, Wb-weighted RMS [m/s^2]
float64 wz_lateral                      # Sperling W_z, lateral [1]; -1 when not configured
bool valid_lateral
string reason_lateral                   # '' when valid; 'disabled', 'gap'
float64 cc_lateral_mps2                 # EN 12299 C_c, Wd-weighted RMS [m/s^2]

float64 speed_mps                       # mean speed over the window [m/s]; -1 when unknown
float64 chainage_m                      # chainage at the window end [m]; 0 when unknown
string line                             # the configured line
string segment_id                       # segment at the end of the window; '' outside any

float64 wz_predicted                    # prediction for segment_id at speed_mps [1]; -1 if none
uint8 prediction_source                 # SOURCE_*
string prediction_version               # model or table version of the prediction
bool prediction_extrapolated            # the prediction lies outside its fitted range
