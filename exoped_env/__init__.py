"""exoped: reinforcement-learning environments for the Exoped lower-limb exoskeleton.

Importing the package registers the environments with Gymnasium::

    import gymnasium as gym
    import exoped_env  # noqa: F401

    env = gym.make("Exoped-v2")                         # level ground
    env = gym.make("ExopedObstacles-v2")                # obstacles to step over
    env = gym.make("ExopedWalkTest-v1")                 # as far as the drives allow in 6 min
    envs = gym.make_vec("Exoped-v2", num_envs=32)       # 32 in one process, one batched tick

The numeric core (``exoped_env.core``: planner, pattern generator, kinematics, drives, rewards,
action map, body parameters) needs numpy alone: where Gymnasium is not installed, importing the
package registers nothing and ``import exoped_env.core.gait`` still works.
"""

try:
    import gymnasium
except ImportError:  # the numpy-only core is usable without Gymnasium (and MuJoCo)
    gymnasium = None

__version__ = "0.5.0"

#: control ticks: the registered time limit of Exoped-v2 and ExopedObstacles-v2 (20 s at the
#: default 20 ms tick), and the stride interface's default ``max_episode_ticks``
MAX_EPISODE_STEPS = 1000
#: control ticks: ExopedWalkTest-v1's time limit, its test's 360 s at 20 ms (a test holds
#: it equal to the task's ``round(test_duration / control_dt)``)
WALK_TEST_MAX_EPISODE_STEPS = 18000

if gymnasium is not None:
    gymnasium.register(
        id="Exoped-v2",
        entry_point="exoped_env.envs.exoped:ExopedEnv",
        vector_entry_point="exoped_env.envs.vector:ExopedVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
    gymnasium.register(
        id="ExopedObstacles-v2",
        entry_point="exoped_env.envs.exoped:ExopedObstaclesEnv",
        vector_entry_point="exoped_env.envs.vector:ExopedObstaclesVectorEnv",
        max_episode_steps=MAX_EPISODE_STEPS,
    )
    gymnasium.register(
        id="ExopedWalkTest-v1",
        entry_point="exoped_env.envs.exoped:ExopedWalkTestEnv",
        vector_entry_point="exoped_env.envs.vector:ExopedWalkTestVectorEnv",
        max_episode_steps=WALK_TEST_MAX_EPISODE_STEPS,
    )
