# Keyword arguments of exoped_env.envs.exoped.ExopedWalkTestEnv (ExopedWalkTest-v1), one to one, with their defaults.
# Units and meanings: the class docstring (exoped_env/envs/exoped.py). tests/envs/test_env.py keeps this in sync.
render_mode: null
width: 480
height: 480
decision: tick
max_episode_ticks: null
pilot_height: null
pilot_mass: null
pilot_height_range: [1.55, 1.95]
pilot_bmi_range: [18.5, 30.0]
physics_dt: 0.001
control_dt: 0.02
step_length_range: [0.0, 0.9]
clearance_range: [0.02, 0.2]
step_time_range: [0.7, 4.0]
peak_mode: exact
min_remaining: 0.2
parameter_updates: tick
kp: 4000.0
ki: 4000.0
kd: 400.0
drive_limits: full
ambient_temperature: 25.0
ankle_stiffness: 800.0
ankle_damping: 10.0
torso_support: true
arm_support: 0.15
arm_damping: 20.0
support_stiffness: 3000.0
support_damping: 300.0
friction: 1.0
progress_weight: 1.0
speed_command_range: null  # no speed command: reward_progress
speed_command_period: [3.0, 6.0]
stop_probability: 0.2
speed_filter_time: 1.0
tracking_weight: 1.0
tracking_width: 0.1
smoothness_weight: 0.01
jerk_scale: 10.0
effort_weight: 0.0002
heat_weight: 0.05
overload_weight: 0.05
slip_weight: 2.0
fall_penalty: 50.0
fall_height: 0.75
max_pitch: 0.6
reset_noise_scale: 0.01
test_duration: 360.0  # s: truncation after round(test_duration / control_dt) ticks
