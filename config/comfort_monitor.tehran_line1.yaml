# ROS 2 parameters of comfort_monitor (and managed_comfort_monitor):
#   comfort_monitor --ros-args --params-file THIS_FILE [-r __ns:=/car1]
# Keyed /** so a renamed or namespaced node reads them too. Every parameter, its default, bounds
# and meaning: trc_monitor/monitor/config.py and docs/monitor.md.
# For the sample bags bags/tehran_line1_30kmh and bags/tehran_line1_50kmh (bags/README.md): their
# sensor's +x points up and -y left, and pose x = 0 is chainage 0.0 m (the first
# segment's start; the bags' trc_monitor.* custom metadata says the same).
/**:
  ros__parameters:
    imu_topic: imu/data                # relative: /car1/imu/data under -r __ns:=/car1
    odom_topic: odom
    prediction_topic: trc/segment_prediction
    line: tehran_line1
    vehicle: tehran_metro
    prediction_source: paper_model     # paper_model | refit | table | none
    prediction_table: ''
    prediction_model: ''               # refit.json of trc study (prediction_source refit)
    prediction_baseline: ''            # baseline.json of trc fleet-baseline
    prediction_fallback: ''            # e.g. 'table,paper_model': the next sources, in order
    vehicle_id: ''                     # this train, for its effect in a baseline
    vertical_axis: '+x'                # signed sensor axis pointing up: +x -x +y -y +z -z
    lateral_axis: '-y'                 # signed sensor axis pointing left, or 'none'
    gravity_mps2: 9.80665              # [0, 10]
    grid_rate_hz: 640.0                # [60, 10000]
    reorder_s: 0.005                   # [0, 1]
    chainage_source: pose_x            # pose_x | speed
    start_chainage_m: 0.0              # chainage at pose x = 0 [m]
    chainage_direction: 1              # 1 | -1
    imu_timeout_s: 0.5
    odom_timeout_s: 1.0
    diagnostics_period_s: 1.0
    imu_batch: 32                      # [1, 10000]
    wz_warn: 2.5                       # [0.01, 10]
    wz_error: 4.5                      # [0.01, 10], > wz_warn
    wz_hysteresis: 0.2
    deviation_warn: 0.2
    deviation_error: 0.4
    deviation_hysteresis: 0.05
    deviation_z_warn: 3.0              # against a baseline: ln(measured / predicted) / spread
    deviation_z_error: 5.0
    deviation_z_hysteresis: 0.5
    deviation_min_ratio: 0.05          # and measured / predicted - 1 at least this
