"""The tasks the tick serves, each behind ``exoped_env.sim.task.Task``: what an episode asks.

``walking`` (level walking: base observation, reward terms, falls), ``command`` (the user's
commanded speed), ``obstacles`` (a course of boxes to step over), ``walk_test`` (a timed test's
clock). An env face (``exoped_env.envs``) names the tasks it is made of.
"""
