# Realistic sensor noise of a Hylos-class rover (docs/sim.md, "Sensor noise"): the
# sim_bridge noise parameters `run_scenario --sensor-noise` applies (standard deviations,
# drawn afresh at every control step, seeded by the run's seed). The bridge's own default
# is exact sensors.
noise.attitude: 0.0017          # rad (0.1 deg): inclinometer roll and pitch in motion
noise.gyro: 0.002               # rad/s (0.11 deg/s): MEMS rate gyro at a 50 Hz bandwidth
noise.accel: 0.02               # m/s^2: MEMS accelerometer at a 50 Hz bandwidth
noise.encoder_resolution: 0.0015  # rad: 12-bit absolute encoders (2 pi / 4096)
noise.joint_velocity: 0.01      # rad/s: the drives' filtered encoder rates
noise.contact_force: 1.0        # N per component: wheel force sensors, ~3 % of a 30 N load
