"""Controllers selectable by name, each built as a sub-diagram with the same ports.

Every method's factory takes a ``MethodInputs`` and returns a Diagram with

- inputs ``X_WGoal`` (abstract RigidTransform: the grasp goal as the method sees it),
  ``X_WE`` (abstract RigidTransform: the measured grasp-frame pose) and ``robot_state``
  (the arm's measured [q, v]);
- outputs ``desired_state`` ([q_d, v_d] for the plant's PD actuators) and
  ``commanded_velocity`` (the joint velocities commanded, rad/s).

Optional inputs, connected when a method declares them: ``velocity_scale`` (the perception
side's [0, 1] factor that ramps the arm to rest when the target is lost) and ``keypoints_W``
(the target's measured keypoints in world, 3n, NaN where unmeasured). Further outputs are
method-specific (e.g. ``control_point`` for ours).
"""

from dataclasses import dataclass

from dct_drake.methods import dct as _dct
from dct_drake.methods import global_plan as _global_plan
from dct_drake.methods import global_plan_opt as _global_plan_opt
from dct_drake.methods import ibvs as _ibvs
from dct_drake.methods import pbvs as _pbvs
from dct_drake.methods import predictive as _predictive
from dct_drake.methods import predictive_obstacle as _predictive_obstacle


@dataclass(frozen=True, kw_only=True)
class MethodInputs:
    """What a method factory needs to build its controller."""

    scenario: object
    plant: object
    model_instance: object
    frame_E: object


METHODS = {
    "dct": _dct.make_dct_controller,
    "dct-keypoint": _dct.make_dct_keypoint_controller,
    "dct-classic-forcing": _dct.make_dct_classic_forcing_controller,
    "dct-no-timescale": _dct.make_dct_no_timescale_controller,
    "dmp-goal-switch": _dct.make_dmp_goal_switch_controller,
    "dct-paper": _dct.make_dct_paper_controller,
    "dct-keypoint-paper": _dct.make_dct_keypoint_paper_controller,
    "dct-no-filter": _dct.make_dct_no_filter_controller,
    "dct-white-noise-filter": _dct.make_dct_white_noise_filter_controller,
    "dct-any-maneuver": _dct.make_dct_any_maneuver_controller,
    "dct-restart-each-frame": _dct.make_dct_restart_each_frame_controller,
    "dct-no-feedforward": _dct.make_dct_no_feedforward_controller,
    "dct-fixed-eta": _dct.make_dct_fixed_eta_controller,
    "dct-se3-rule": _dct.make_dct_se3_rule_controller,
    "dct-ff-rate-limit": _dct.make_dct_ff_rate_limit_controller,
    "dct-no-coupling": _dct.make_dct_no_coupling_controller,
    "dct-no-detour": _dct.make_dct_no_detour_controller,
    "pbvs": _pbvs.make_pbvs_controller,
    "pbvs-ff": _pbvs.make_pbvs_ff_controller,
    "ibvs": _ibvs.make_ibvs_controller,
    "predictive": _predictive.make_predictive_controller,
    "global-plan": _global_plan.make_global_plan_controller,
    "global-plan-opt": _global_plan_opt.make_global_plan_opt_controller,
    "predictive-obstacle": _predictive_obstacle.make_predictive_obstacle_controller,
}


def make_controller(method, inputs):
    """Builds the controller sub-diagram of ``method`` (a name in ``METHODS``)."""
    try:
        factory = METHODS[method]
    except KeyError:
        raise ValueError(
            f"unknown method {method!r}; choose one of {', '.join(sorted(METHODS))}"
        ) from None
    return factory(inputs)
