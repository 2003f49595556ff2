"""exoped: reinforcement-learning environments for the Exoped lower-limb exoskeleton.

Importing the package registers the environments with Gymnasium::

    import gymnasium as gym
    import exoped_env  # noqa: F401

    env = gym.make("Exoped-v1")                         # level ground
    env = gym.make("ExopedObstacles-v1")                # obstacles to step over
    envs = gym.make_vec("Exoped-v1", num_envs=32)       # 32 in one process, one batched tick

The numeric core (``exoped_env.core``: planner, pattern generator, kinematics, drives, rewards,
action map, body parameters) needs numpy alone: where Gymnasium is not installed, importing the
package registers nothing and ``import exoped_env.core.gait`` still works.
"""

try:
    import gymnasium
except ImportError:  # the numpy-only core is usable without Gymnasium (and MuJoCo)
    gymnasium = None

__version__ = "0.3.0"

MAX_EPISODE_STEPS = 1000  # control ticks: 20 s at the default 20 ms tick

if gymnasium is not None:
    gymnasium.register(
        id="Exoped-v1",
        entry_point="exoped_env.env:ExopedEnv",
        vector_entry_point="exoped_env.vector:ExopedVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
    gymnasium.register(
        id="ExopedObstacles-v1",
        entry_point="exoped_env.env:ExopedObstaclesEnv",
        vector_entry_point="exoped_env.vector:ExopedObstaclesVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
