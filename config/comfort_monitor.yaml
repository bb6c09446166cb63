# ROS 2 parameters of comfort_monitor: comfort_monitor --ros-args --params-file THIS_FILE
# Every parameter, its default and its meaning: trc_monitor/monitor/config.py and docs/monitor.md.
comfort_monitor:
  ros__parameters:
    imu_topic: /imu/data
    odom_topic: /odom
    prediction_topic: /trc/segment_prediction
    line: isfahan_line1
    vehicle: isfahan_metro
    prediction_source: paper_model     # paper_model | refit | table | none
    prediction_table: ''
    prediction_model: ''               # refit.json of trc study (prediction_source refit)
    vertical_axis: '+z'                # signed sensor axis pointing up
    lateral_axis: '+y'                 # signed sensor axis pointing left, or 'none'
    gravity_mps2: 9.80665
    grid_rate_hz: 640.0
    reorder_s: 0.005
    chainage_source: pose_x            # pose_x | speed
    chainage_direction: 1
    imu_timeout_s: 0.5
    odom_timeout_s: 1.0
    diagnostics_period_s: 1.0
    imu_batch: 32
    wz_warn: 2.5
    wz_error: 4.5
    wz_hysteresis: 0.2
    deviation_warn: 0.2
    deviation_error: 0.4
    deviation_hysteresis: 0.05
