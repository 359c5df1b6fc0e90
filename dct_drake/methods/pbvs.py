"""Position-based visual servoing baselines: ``pbvs`` and ``pbvs-ff``.

``pbvs``: ``V_WE = sat(lambda [rotvec(R_Goal R_E^T); p_Goal - p_E])`` on the measured grasp
pose, saturated to the Gen3's Cartesian limits (0.5 m/s, 1.74 rad/s) by the rule every method
shares (``dct_drake.saturation``: one common scale on the whole twist), then the shared
differential-IK commander (joint speed cap, position limits, control rate).

``pbvs-ff``: the same plus the goal's twist as feed-forward: the textbook fix for a moving
target, which removes the proportional law's steady lag ``v_target / lambda``. The twist is
the shared goal estimate's (``dct_drake.systems.goal_estimation``); with the raw goal
(``estimator: raw``) an alpha-beta filter of the goal samples
(``common.connect_goal_velocity``).

Parameters, fixed for every trial:

- lambda, ``baselines.pbvs_gain`` 8 1/s and ``baselines.pbvs_ff_gain`` 2 1/s
  (``scenario.BaselineGains``): of 2, 4 and 8, swept on dev seeds with both detector
  profiles by ``benchmarks/tune_methods.py`` (``experiments/tuning-dev/``), the value its
  fixed rule picks (highest SR, then fewer controller-caused band exits, then shorter Dur.).
- with the raw goal, the alpha-beta gain ``common.RAW_GOAL_VELOCITY_ALPHA = 0.3``: of 0.1,
  0.2 and 0.3, it lagged the 0.5 Hz sine least (mean error in 3.5-5 s of the mixed scenario
  2.0 mm against 6.7 mm with 0.1, at lambda 3). The price: a 3 cm step in the goal kicks the
  velocity estimate by beta / dt * 3 cm = 0.16 m/s.
"""

from pydrake.systems.framework import DiagramBuilder

from dct_drake.methods.common import add_diff_ik, connect_goal_velocity, export_diff_ik
from dct_drake.systems.baselines import PbvsController



def _make(inputs, *, feedforward):
    builder = DiagramBuilder()
    gains = inputs.scenario.baselines
    law = builder.AddNamedSystem("pbvs", PbvsController(
        gain=gains.pbvs_ff_gain if feedforward else gains.pbvs_gain))
    diff_ik = add_diff_ik(builder, inputs)
    builder.ExportInput(law.GetInputPort("X_WGoal"), "X_WGoal")
    builder.ExportInput(law.GetInputPort("X_WE"), "X_WE")
    if feedforward:
        connect_goal_velocity(builder, inputs, law.GetInputPort("V_WGoal_feedforward"))
    builder.Connect(law.get_output_port(), diff_ik.GetInputPort("V_WE_desired"))
    export_diff_ik(builder, diff_ik)
    diagram = builder.Build()
    diagram.set_name("pbvs_ff_controller" if feedforward else "pbvs_controller")
    return diagram


def make_pbvs_controller(inputs):
    """Proportional pose-residual servoing."""
    return _make(inputs, feedforward=False)


def make_pbvs_ff_controller(inputs):
    """Proportional pose-residual servoing plus the estimated goal twist as feed-forward."""
    return _make(inputs, feedforward=True)
