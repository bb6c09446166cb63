# A comfort alert raised or cleared by comfort_monitor. Levels follow diagnostic_msgs.

uint8 OK=0                              # a cleared alert
uint8 WARN=1
uint8 ERROR=2

uint8 REASON_ABSOLUTE_LIMIT=1           # rolling W_z above a Sperling limit
uint8 REASON_ABOVE_PREDICTION=2         # a segment's measured W_z above prediction by a margin
uint8 REASON_SENSOR_FAULT=3             # stuck, misaligned or non-finite accelerometer data
uint8 REASON_DATA_LOSS=4                # windows invalid because samples were missing

std_msgs/Header header                  # stamp: when the rule fired (data time)
uint8 level                             # OK, WARN, ERROR
uint8 reason                            # REASON_*
bool active                             # true raised, false cleared
string line
string segment_id                       # '' when not tied to a segment
string text                             # for a person
float64 value                           # the value that fired the rule (unit in text)
float64 threshold                       # the limit it was compared with
float64 wz_predicted                    # [1]; -1 when not relevant
