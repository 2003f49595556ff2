"""The Gymnasium faces over the tick: the single envs (``exoped``, over ``face``), the vector
envs (``vector``), the keyword arguments' grouping (``arguments``) and a rollout helper."""
