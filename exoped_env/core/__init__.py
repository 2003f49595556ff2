"""The numeric core of exoped: everything a controller of the real exoskeleton needs, numpy only.

These modules import only numpy, the standard library and each other: no Gymnasium, no MuJoCo,
no torch. A robot controller can run the paper's planner and pattern generator on the pilot's
leg lengths, map a policy's action to gait parameters and track the drives' heating without the
simulation stack installed; ``exoped_env.model`` (the MuJoCo body), ``exoped_env.sim`` (the
tick), ``exoped_env.tasks`` and ``exoped_env.envs`` (the Gymnasium faces) build on them.

Modules:

- ``planner``: the paper's real-time planners T_x and T_y (Theorems 1 and 2), built on
  ``minimum_jerk`` (the polynomials of Lemmas 1 and 2); ``peak``: the peak weight k (eq. 20
  and the exact search); ``planner_batch``: the planners evaluated for many coordinates at once.
- ``gait``: the walking pattern generator (Tables 1-2, eqs. 22-23): ``GaitGenerator`` and,
  re-exported from the modules it is split into, ``GaitParams`` (``gait_params``), the samples
  (``gait_sample``), the stride's boundary conditions (``stride``) and ``BatchGaitGenerator``
  (``gait_state``: its per-env state; ``gait_batch``: its planning of a tick).
- ``kinematics``: forward and inverse leg kinematics and the Jacobian (eqs. 1-3).
- ``drive_data``: the drives' data (EC 90 flat + gearhead, with sources) and the MuJoCo dcmotor
  settings as plain numbers; ``actuators``: torque limits, current and power, the housing
  thermal node and the derating (and re-exports of ``drive_data``).
- ``rewards``: the reward terms and their weights.
- ``actions``: the action map between a policy's [-1, 1] actions and the gait parameters.
- ``experiments``: the paper's experiment schedules of gait parameters.
- ``body``: the pilot's body parameters (Winter's anthropometry) and the leg lengths shared by
  the model, the planner and the inverse kinematics.
- ``checks``: the argument checks every module shares (one wording for every bad number).

Import the modules themselves (``from exoped_env.core.gait import GaitGenerator``); this package
imports none of them.
"""
