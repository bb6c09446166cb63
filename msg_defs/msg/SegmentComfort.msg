# One completed traverse of a segment: measured against predicted W_z (Sadeghi et al. Table 7).
# Published by comfort_monitor when the train leaves the segment.

std_msgs/Header header                  # stamp: exit time
string line
string segment_id
float64 chainage_start_m                # segment start [m]
float64 chainage_end_m                  # segment end [m]
builtin_interfaces/Time entry_time
builtin_interfaces/Time exit_time
bool complete                           # entered and left from known positions

float64 wz_measured                     # Sperling W_z over the traverse [1]; -1 when not valid
bool valid
string reason                           # '' when valid; 'too_short', 'gap', 'too_long'
float64 wz_predicted                    # [1]; -1 when no prediction
uint8 prediction_source                 # ComfortIndex.SOURCE_*
string prediction_version
bool extrapolated                       # the prediction lies outside its fitted range
float64 deviation                       # wz_measured - wz_predicted [1]; 0 when either is
float64 deviation_ratio                 # wz_measured / wz_predicted - 1 [1]; 0 when either is

float64 speed_min_mps                   # speed range over the traverse [m/s]
float64 speed_max_mps
float64 speed_mean_mps
uint32 sample_count                     # accelerometer grid samples in the traverse
