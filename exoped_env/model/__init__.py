"""The MuJoCo model of a pilot in Exoped, as an MjSpec: one source of every length and mass.

``spec`` builds it (``build_spec``, ``build_model``) from the parts: ``body`` (the pilot's
segments and the exoskeleton's links), ``exo`` (the exoskeleton's parameters and joint limits),
``drives`` (the ``dcmotor`` actuators and the arms), ``ground`` (floor and obstacle boxes) and
``index`` (the compiled model's addresses that the tick reads).
"""
