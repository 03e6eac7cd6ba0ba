# Parameters of ubot5_console's console_node (scripts/console.sh starts it with this file).
console_node:
  ros__parameters:
    host: 127.0.0.1                 # 127.0.0.1 = this machine only; 0.0.0.0 exposes the controls
    port: 8090                      # 0 = any free port (the log says which)
    web_root: ""                    # "" = the package's web/ folder
    update_rate_hz: 20.0            # state updates per second sent to the page [Hz]
    history_window_s: 30.0          # span of the plots [s]
    sensor_stale_after_s: 0.5       # pose, wrenches, currents, compliance state [s]
    temperature_stale_after_s: 1.0  # motor temperatures (published at 10 Hz) [s]
    navigator_stale_after_s: 2.0    # navigator status (2 Hz and on change) [s]
    service_timeout_s: 10.0         # planner and navigator calls [s]
    tare_timeout_s: 40.0            # tare calls (wait for settled currents, up to 30 s) [s]
    wrench_topic: wrench_filtered   # under {arm}_arm/: wrench_filtered (5 Hz low-pass) or wrench
    max_grid_cells: 1000000
    max_path_points: 2000
