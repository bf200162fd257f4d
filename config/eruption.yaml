# Parameters of `ros2 run ballistic_sim eruption --ros-args --params-file config/eruption.yaml`.
eruption:
  ros__parameters:
    scene: stromboli_table2      # a scene YAML path, or the name of a scene shipped in config/
    seed: -1                     # -1: the scene's own seed
    real_time_factor: 1.0        # 1.0 = real time, 0.0 = as fast as possible
    state_rate: 50.0             # Hz of sim time for /eruption/particles
    marker_rate: 10.0            # Hz of sim time for /eruption/markers (<= state_rate)
    publish_clock: true          # /clock, for nodes running with use_sim_time:=true
    frame_id: vent
    collisions: true
    loop: false                  # restart with the next seed when the eruption ends
    wait_for_subscribers: 0      # start only once this many subscribers match the event topics
    engine: compiled             # compiled (numba) or python (the reference engine): same messages
    events: each                 # each: a message per collision and deposit; batched: one per state tick
                                 # (/eruption/collision_batches, /eruption/deposit_batches; for 2e4 bombs and more)
    segment_events: 65536        # the run is computed ~this many events at a time as it streams (memory: one
                                 # window of events); 0: the whole eruption before the first message
