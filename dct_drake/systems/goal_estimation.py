"""The goal estimate every method reads: one stage between perception and the controllers.

Perception holds the pose of the last accepted frame (``TargetEstimator``) and its grasp goal;
that goal changes in steps at the camera's frame rate, late by the camera's latency, with the
detector's noise. With ``estimator: filtered`` (the default of every method but the paper's
own version) the stage filters it (``GoalFilterSystem``: the two-model SE(3) Kalman filter of
``dct_drake.goal_filter``, each frame stamped with its capture time) and predicts it to the
present, so every controller reads the same latency-compensated goal, its twist and its
uncertainty. With ``estimator: raw`` it passes the held goal on unchanged, as measured (the
ablation: then a method estimates the goal's motion itself, or not at all).

The keypoint laws get keypoints consistent with the goal they are given: with the filter,
the box's model corners placed at the filtered target pose, all of them (a corner is a
corner whether or not this frame measured it); raw, the last frame's inlier keypoints.
A keypoint law fed raw keypoints while the pose law reads the filtered goal would be fed
another detector's noise; the model corners carry exactly the filter's estimate and nothing
else.

``add_goal_estimation`` adds the stage to a builder; the station (``dct_drake.station``)
and the LCM controller process (``dct_drake.hardware``) both call it.
"""

from dataclasses import dataclass
import functools

import numpy as np

from pydrake.common.value import Value
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem, ValueProducer

from dct_drake.goal_filter import GoalFilter, latest_capture_time
from dct_drake.estimators import ESTIMATORS
from dct_drake.systems.sensing import pose_to_vector
from dct_drake.systems.shared_state import Shared

class GoalFilterSystem(LeafSystem):
    """The goal estimate: a ``dct_drake.goal_filter.GoalFilter`` of the perceived goal,
    predicted to the present.

    .. pydrake_system::

        name: GoalFilterSystem
        input_ports:
        - X_WGoal
        output_ports:
        - X_WGoal_filtered
        - X_WGoal_filtered_vector
        - V_WGoal
        - sigma_WGoal

    Every ``period_s`` the input is compared with the last value the filter took: the
    perception side holds its estimate between accepted frames, so a changed value is a new
    measurement. With ``every_tick`` (ground-truth perception: the input is the present
    truth, not a held frame) every tick is one, changed or not: a target that stops must be
    measured standing, or the filter would coast on at its last twist. The capture time is
    ``capture_time(t)`` (the camera's known schedule; the tick time with ground-truth
    perception). The outputs are the estimate at the present
    time: pose, twist ``[w; v]`` (rad/s, m/s; world, about the goal's origin) and the
    per-axis standard deviation of the pose ``[rotation; position]`` (rad, m). Before the
    first measurement they are the input, zero and NaN. With ``shrink_twist`` the twist is
    ``GoalEstimate.shrunk_twist``: each component scaled down by how little the filter can
    tell it from its noise, so a method that feeds the twist forward does not feed the noise.
    """

    def __init__(self, *, period_s, capture_time=None, make_filter=None, every_tick=False,
                 shrink_twist=False):
        super().__init__()
        self._shrink_twist = bool(shrink_twist)
        self._capture_time = capture_time if capture_time is not None else (lambda t: t)
        self._every_tick = bool(every_tick)
        self._make_filter = make_filter if make_filter is not None else GoalFilter
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        # (filter, last measured 3x4 matrix)
        self._state_index = self.DeclareAbstractState(Value[object](Shared(None)))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._reset)
        self.DeclarePeriodicUnrestrictedUpdateEvent(period_s, 0.0, self._update)
        self.DeclareAbstractOutputPort(
            "X_WGoal_filtered", lambda: Value(RigidTransform()), self._calc_pose
        )
        self.DeclareVectorOutputPort("X_WGoal_filtered_vector", 12, self._calc_pose_vector)
        self.DeclareVectorOutputPort("V_WGoal", 6, self._calc_velocity)
        self.DeclareVectorOutputPort("sigma_WGoal", 6, self._calc_sigma)
        # Every output asks for the estimate at the present time: computed once.
        self._estimate_entry = self.DeclareCacheEntry(
            description="estimate",
            value_producer=ValueProducer(
                allocate=lambda: Value[object](None), calc=self._calc_estimate),
            prerequisites_of_calc={
                self.abstract_state_ticket(self._state_index),
                self.time_ticket(),
            },
        )

    def _reset(self, context, state):
        state.get_mutable_abstract_state(self._state_index).set_value(
            Shared((self._make_filter(), None))
        )

    def filter(self, context):
        """The ``GoalFilter`` in ``context``."""
        return context.get_abstract_state(self._state_index).get_value().value[0]

    def _update(self, context, state):
        goal_filter, last = context.get_abstract_state(self._state_index).get_value().value
        X = self._goal_port.Eval(context)
        M = X.GetAsMatrix34()
        if not self._every_tick and last is not None and np.array_equal(M, last):
            return
        if not np.all(np.isfinite(M)):
            return
        goal_filter = goal_filter.copy()
        t_capture = self._capture_time(context.get_time())
        if goal_filter.last_time is not None:
            # Never before the last measurement (a frame delivered out of schedule).
            t_capture = max(t_capture, goal_filter.last_time)
        goal_filter.update(t_capture, X)
        state.get_mutable_abstract_state(self._state_index).set_value(Shared((goal_filter, M)))

    def _estimate(self, context):
        """The filter's estimate at the present time (None before a measurement), cached."""
        return self._estimate_entry.Eval(context)

    def _calc_estimate(self, context, value):
        goal_filter = context.get_abstract_state(self._state_index).get_value().value[0]
        value.set_value(goal_filter.predict(context.get_time()))

    def _pose(self, context):
        estimate = self._estimate(context)
        return self._goal_port.Eval(context) if estimate is None else estimate.X

    def _calc_pose(self, context, output):
        output.set_value(self._pose(context))

    def _calc_pose_vector(self, context, output):
        output.SetFromVector(pose_to_vector(self._pose(context)))

    def _calc_velocity(self, context, output):
        estimate = self._estimate(context)
        if estimate is None:
            output.SetFromVector(np.zeros(6))
        else:
            output.SetFromVector(estimate.shrunk_twist() if self._shrink_twist else estimate.V)

    def _calc_sigma(self, context, output):
        estimate = self._estimate(context)
        output.SetFromVector(np.full(6, np.nan) if estimate is None else estimate.sigma)


class ModelKeypoints(LeafSystem):
    """The box's model keypoints at a goal pose: ``p_WK = X_WGoal X_TG^-1 p_TK``.

    .. pydrake_system::

        name: ModelKeypoints
        input_ports:
        - X_WGoal
        - keypoints_W_measured
        output_ports:
        - keypoints_W

    ``keypoints_W`` (3n, m) follow ``p_TK``'s labelling, as the goal's target pose does (the
    perception side resolved the box's symmetry in both). They are NaN while the measured
    keypoints are all NaN (nothing accepted yet), so a keypoint law waits as it does on
    perception's own keypoints.
    """

    def __init__(self, *, X_TG, p_TK):
        super().__init__()
        self._X_GT = X_TG.inverse()
        self._p_TK = np.asarray(p_TK, dtype=float).reshape(-1, 3)
        n = len(self._p_TK)
        self._goal_port = self.DeclareAbstractInputPort("X_WGoal", Value(RigidTransform()))
        self._measured_port = self.DeclareVectorInputPort("keypoints_W_measured", 3 * n)
        self.DeclareVectorOutputPort("keypoints_W", 3 * n, self._calc_keypoints)

    def _calc_keypoints(self, context, output):
        if np.all(np.isnan(self._measured_port.Eval(context))):
            output.SetFromVector(np.full(self._p_TK.size, np.nan))
            return
        X_WT = self._goal_port.Eval(context).multiply(self._X_GT)
        output.SetFromVector(X_WT.multiply(self._p_TK.T).T.ravel())


def goal_capture_time(perception, control_rate_hz):
    """t -> capture time of the newest goal the controller can see at tick t: the camera's
    schedule (frames at the frame rate, delivered after the latency, read by the estimator
    one control tick later), or None (the tick time itself) with ground-truth perception."""
    if perception.mode == "ground_truth":
        return None
    return functools.partial(
        latest_capture_time, frame_rate_hz=perception.frame_rate_hz,
        latency_s=perception.latency_s, delay_s=1.0 / control_rate_hz)


def goal_filter_factory(config):
    """A no-argument callable making the ``GoalFilter`` of a ``goal_filter:`` section
    (``scenario.GoalFilterConfig``)."""
    return functools.partial(
        GoalFilter, correlated_noise=config.correlated_noise,
        maneuver_agreement=config.maneuver_agreement,
        disagreement_frames=config.disagreement_frames,
        min_steady_frames=config.min_steady_frames)


@dataclass(frozen=True, kw_only=True)
class GoalEstimation:
    """What the stage gives the controllers: port handles in the builder."""

    estimator: str
    """``filtered`` or ``raw``."""
    X_WGoal: object
    """The goal every controller reads (abstract RigidTransform)."""
    X_WGoal_vector: object
    keypoints_W: object
    """Keypoints consistent with ``X_WGoal`` (3n, m)."""
    V_WGoal: object = None
    """The goal's twist [w; v] (rad/s, m/s); None raw (nothing estimates it)."""
    sigma_WGoal: object = None
    """The estimate's per-axis standard deviation [rotation; position] (rad, m); None raw."""
    goal_filter: object = None
    """The ``GoalFilterSystem``; None raw."""


def add_goal_estimation(builder, *, estimator, goal_filter_config, perception, control_rate_hz,
                        X_WGoal, X_WGoal_vector, keypoints_W, X_TG, p_TK):
    """Adds the goal-estimation stage after perception's held goal ``X_WGoal`` (and its
    ``X_WGoal_vector``) and keypoints ``keypoints_W`` (output ports); returns a
    ``GoalEstimation``. ``estimator`` is one of ``ESTIMATORS``."""
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator {estimator!r}: must be one of {ESTIMATORS}")
    if estimator == "raw":
        return GoalEstimation(estimator=estimator, X_WGoal=X_WGoal,
                              X_WGoal_vector=X_WGoal_vector, keypoints_W=keypoints_W)
    goal = builder.AddNamedSystem("goal_filter", GoalFilterSystem(
        period_s=1.0 / control_rate_hz,
        capture_time=goal_capture_time(perception, control_rate_hz),
        make_filter=goal_filter_factory(goal_filter_config),
        every_tick=perception.mode == "ground_truth",
        shrink_twist=goal_filter_config.twist_shrinkage))
    builder.Connect(X_WGoal, goal.GetInputPort("X_WGoal"))
    corners = builder.AddNamedSystem("goal_keypoints", ModelKeypoints(X_TG=X_TG, p_TK=p_TK))
    builder.Connect(goal.GetOutputPort("X_WGoal_filtered"), corners.GetInputPort("X_WGoal"))
    builder.Connect(keypoints_W, corners.GetInputPort("keypoints_W_measured"))
    return GoalEstimation(
        estimator=estimator,
        X_WGoal=goal.GetOutputPort("X_WGoal_filtered"),
        X_WGoal_vector=goal.GetOutputPort("X_WGoal_filtered_vector"),
        keypoints_W=corners.get_output_port(),
        V_WGoal=goal.GetOutputPort("V_WGoal"),
        sigma_WGoal=goal.GetOutputPort("sigma_WGoal"),
        goal_filter=goal,
    )
