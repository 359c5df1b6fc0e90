"""Predictive baseline (``predictive``), the TSCTO category: short-horizon trajectory QP.

Each control tick the goal's twist is taken from the shared goal estimate
(``dct_drake.systems.goal_estimation``; with the raw goal, an alpha-beta filter of its samples,
``common.connect_goal_velocity``), the goal is predicted at constant velocity over the horizon, and
``HorizonQp`` (a Drake ``MathematicalProgram`` solved by Clarabel) plans the grasp frame's
twists over the horizon under per-component velocity and acceleration bounds, tracking the
predicted goal in position and orientation (the residual linearised as
``de/dt = V_goal - V``). The first twist goes to the shared differential-IK commander.

Parameters, fixed for every trial:

- horizon ``NUM_STEPS = 10`` steps of ``STEP_S = 0.05`` s (0.5 s), terminal weight 5,
  smoothness weight 0.1 (on |V_k - V_{k-1}|^2, against |e_k|^2 in m and rad; both in the
  scenario's ``baselines:`` section, ``scenario.BaselineGains``; the smoothness of 0.005,
  0.02 and 0.1 picked on dev seeds by ``benchmarks/tune_methods.py``,
  ``experiments/tuning-dev/``);
- bounds per component: 0.5 m/s, 1.74 rad/s (the Gen3's Cartesian limits), 2 m/s^2,
  6 rad/s^2, the first step's against the previous command over one control period;

A solve takes about 0.6 ms (median) on this machine.
"""

from pydrake.systems.framework import DiagramBuilder

from dct_drake.methods.common import add_diff_ik, connect_goal_velocity, export_diff_ik
from dct_drake.scenario import BaselineGains
from dct_drake.systems.baselines import HorizonQp, PredictiveController

NUM_STEPS = 10
STEP_S = 0.05
MAX_LINEAR_ACCELERATION = 2.0
"""m/s^2, per component."""
MAX_ANGULAR_ACCELERATION = 6.0
"""rad/s^2, per component."""


def make_horizon_qp(period_s, qp_class=HorizonQp, *, gains=None):
    """The predictive baseline's QP (``qp_class``, a ``HorizonQp``) with the documented
    parameters, the weights of ``gains`` (a ``scenario.BaselineGains``; default its
    defaults)."""
    gains = BaselineGains() if gains is None else gains
    return qp_class(
        num_steps=NUM_STEPS,
        step_s=STEP_S,
        period_s=period_s,
        terminal_weight=gains.predictive_terminal_weight,
        smoothness=gains.predictive_smoothness,
        max_linear_acceleration=MAX_LINEAR_ACCELERATION,
        max_angular_acceleration=MAX_ANGULAR_ACCELERATION,
    )


def make_predictive_controller(inputs):
    """Goal-velocity estimate, constant-velocity prediction, short-horizon QP."""
    period = 1.0 / inputs.scenario.control_rate_hz
    return make_predictive_diagram(
        inputs, PredictiveController(
            qp=make_horizon_qp(period, gains=inputs.scenario.baselines), period_s=period),
        name="predictive")


def make_predictive_diagram(inputs, law, *, name):
    """The controller diagram around a ``PredictiveController`` ``law`` (added as ``name``):
    the goal-velocity estimator feeding it, the shared differential-IK commander after it.
    A ``q_commanded`` input of the law is fed the joint interpolator's output, and a
    ``moving_obstacle_poses`` input is exported (the tracking diagram connects it)."""
    builder = DiagramBuilder()
    builder.AddNamedSystem(name, law)
    diff_ik = add_diff_ik(builder, inputs)
    builder.ExportInput(law.GetInputPort("X_WGoal"), "X_WGoal")
    builder.ExportInput(law.GetInputPort("X_WE"), "X_WE")
    connect_goal_velocity(builder, inputs, law.GetInputPort("V_WGoal"))
    if law.HasInputPort("q_commanded"):
        builder.Connect(builder.GetSubsystemByName("joint_interpolator").get_output_port(),
                        law.GetInputPort("q_commanded"))
    if law.HasInputPort("moving_obstacle_poses"):
        builder.ExportInput(law.GetInputPort("moving_obstacle_poses"), "moving_obstacle_poses")
    builder.Connect(law.get_output_port(), diff_ik.GetInputPort("V_WE_desired"))
    export_diff_ik(builder, diff_ik)
    diagram = builder.Build()
    diagram.set_name(f"{name}_controller")
    return diagram
