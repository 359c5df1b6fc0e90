"""Controllers selectable by name, each built as a sub-diagram with the same ports.

Every method's factory takes a ``MethodInputs`` and returns a Diagram with

- inputs ``X_WGoal`` (abstract RigidTransform: the grasp goal as the method sees it),
  ``X_WE`` (abstract RigidTransform: the measured grasp-frame pose) and ``robot_state``
  (the arm's measured [q, v]);
- outputs ``desired_state`` ([q_d, v_d] for the plant's PD actuators) and
  ``commanded_velocity`` (the joint velocities commanded, rad/s).

Optional inputs, connected when a method declares them: ``velocity_scale`` (the perception
side's [0, 1] factor that ramps the arm to rest when the target is lost), ``keypoints_W``
(the target's keypoints in world, 3n, NaN where unknown, consistent with ``X_WGoal``) and,
with the filtered goal (``MethodInputs.estimator``), ``V_WGoal`` (the goal's twist [w; v],
rad/s and m/s, world). Every method reads its goal from the same estimation stage
(``dct_drake.systems.goal_estimation``). Further outputs are
method-specific (e.g. ``control_point`` for ours).

Methods are data (``registry``): a ``MethodSpec`` names a factory, a category and a scenario
overlay; ``METHODS`` maps every name to its spec. A controller from outside the package is
named by its import string (``package.module:factory``) or an entry point of group
``dct_drake.methods``. The controllers' modules are imported when one is built, not here.
"""

from dataclasses import dataclass

from dct_drake.estimators import DEFAULT_ESTIMATOR

from dct_drake.methods.registry import (
    ENTRY_POINT_GROUP,
    METHOD_CATEGORIES,
    METHODS,
    PAPER_METHODS,
    MethodError,
    MethodSpec,
    is_baseline,
    make_controller,
    method_source,
    method_spec,
    register,
)


@dataclass(frozen=True, kw_only=True)
class MethodInputs:
    """What a method factory needs to build its controller."""

    scenario: object
    plant: object
    model_instance: object
    frame_E: object
    estimator: str = DEFAULT_ESTIMATOR
    """The goal estimate the ``X_WGoal`` input carries (``filtered``: then ``V_WGoal`` is the
    goal's estimated twist; ``raw``: no twist is given, a method estimates it or not)."""


__all__ = [
    "ENTRY_POINT_GROUP", "METHOD_CATEGORIES", "METHODS", "PAPER_METHODS", "MethodError",
    "MethodInputs", "MethodSpec", "is_baseline", "make_controller", "method_source", "method_spec",
    "register",
]
