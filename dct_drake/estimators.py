"""The goal estimates a method can be given (scenario field ``estimator``, ``--estimator``,
``MethodSpec.estimator``); the stage that makes them is ``dct_drake.systems.goal_estimation``.
No Drake here: the method registry checks its specs against these names at import."""

ESTIMATORS = ("filtered", "raw")
"""``filtered``: the shared SE(3) goal filter, latency-compensated; ``raw``: the held
perceived goal, as measured."""

DEFAULT_ESTIMATOR = "filtered"
"""What a method reads unless its spec or the trial says otherwise."""
