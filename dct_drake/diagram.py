"""``build_tracking_diagram``: one trial wired, the station and a controller attached to it."""

from dataclasses import dataclass

from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from dct_drake.estimators import DEFAULT_ESTIMATOR
from dct_drake.methods import MethodInputs, method_spec
from dct_drake.station import TrackingStation, attach_controller, make_tracking_station
from dct_drake.work_cell import (  # noqa: F401 (re-exported for callers of diagram)
    PD_GAINS,
    PLANT_TIME_STEP_S,
    WorkCell,
    add_work_cell,
)


@dataclass
class TrackingDiagram:
    """A built trial and the handles that the runner and notebooks need."""

    diagram: object
    plant: object
    scene_graph: object
    model_instance: object
    controller: object
    loggers: dict
    station: TrackingStation
    meshcat_visualizer: object = None
    work_cell: WorkCell = None
    """The arm's model and ports (``dct_drake.work_cell``)."""
    plant_rate_loggers: dict = None
    """Loggers sampling at the plant step (``robot_state``: the measured arm state), for
    bounds that must hold at every plant step (the joint speed cap)."""


LOGGED_PORTS = (
    ("X_WE", "station", "arm.X_WE_vector"),
    ("X_WGoal", "station", "goal.X_WGoal_true_vector"),
    ("robot_state", "station", "arm.state"),
    ("commanded_velocity", "controller", "commanded_velocity"),
    ("penetration", "station", "monitor.penetration"),
    ("perception_status", "station", "goal.status"),
    ("X_WGoal_perceived", "station", "goal.X_WGoal_measured_vector"),
    ("X_WGoal_estimated", "station", "goal.X_WGoal_vector"),
    ("control_point", "controller", "control_point"),
    ("obstacle_clearance", "station", "monitor.obstacle_clearance"),
    ("obstacle_coupling", "controller", "obstacle_coupling"),
    ("command_status", "controller", "command_status"),
)
"""(logged signal name, "station" or "controller", the port it samples), logged when the
station or the controller has that port. ``X_WGoal_perceived`` (the held measurement) is
logged only where perception differs from the truth (a gate exists), ``X_WGoal_estimated``
(what the controller read) only with the filtered goal."""
EXPORTED_CONTROLLER_PORTS = ("safety_counts", "command_status", "command_counts")
"""The controller's outputs exported as ``controller.<name>`` for the trial to read."""


def build_tracking_diagram(scenario, method="dct", *, seed=None, meshcat=None, controller=None,
                           extend=None):
    """Builds the station of ``scenario``, controller ``method`` and loggers.

    ``controller``, when given, is a factory ``MethodInputs -> System`` used instead of the
    method's (``method`` is then only the trial's label): e.g. the driver's stand-in that
    receives the commands of a controller in another process (``dct_drake.hardware``).
    ``extend(builder, station, controller)``, when given, adds further systems (publishers of
    the station's ports) before the diagram is built.

    The arm is ``scenario.robot.plant`` (see ``dct_drake.work_cell``: a discrete PD-controlled
    MultibodyPlant, or the kinematic lag model); the controller commands ``[q_d, v_d]``
    either way. ``seed`` (default: the scenario's) drives every random stream of the trial.
    Loggers sample at the control rate. The diagram exports the station's ports by their
    names (``dct_drake.station``) and the controller's ``controller.safety_counts``.
    """
    seed = scenario.seed if seed is None else int(seed)
    builder = DiagramBuilder()
    if controller is None:
        spec = method_spec(method)
        # The method's view of the scenario sets its goal filter (an ablation's overlay).
        estimator = spec.estimator_for(scenario)
        goal_filter = spec.scenario_for(scenario).goal_filter
    else:
        spec, estimator, goal_filter = None, scenario.estimator or DEFAULT_ESTIMATOR, None
    station = make_tracking_station(builder, scenario, seed=seed, estimator=estimator,
                                    goal_filter=goal_filter)
    plant = station.plant
    inputs = MethodInputs(scenario=scenario, plant=plant, model_instance=station.model_instance,
                          frame_E=station.frame_E, estimator=estimator)
    controller = builder.AddNamedSystem(
        "controller", spec.build(inputs) if controller is None else controller(inputs))
    attach_controller(builder, station, controller)
    if extend is not None:
        extend(builder, station, controller)

    period = 1.0 / scenario.control_rate_hz
    log_ports = {}
    for name, source, port in LOGGED_PORTS:
        if source == "controller" and controller.HasOutputPort(port):
            log_ports[name] = controller.GetOutputPort(port)
        elif source == "station" and port in station.outputs:
            if name == "X_WGoal_perceived" and "goal.status" not in station.outputs:
                continue
            if name == "X_WGoal_estimated" and "goal.V_WGoal" not in station.outputs:
                continue
            log_ports[name] = station.outputs[port]
    loggers = {}
    for name, port in log_ports.items():
        loggers[name] = LogVectorOutput(port, builder, publish_period=period)
        loggers[name].set_name(f"log_{name}")

    robot_state = station.outputs["arm.state"]
    plant_rate_loggers = {
        "robot_state": LogVectorOutput(robot_state, builder, publish_period=plant.time_step())
    }
    plant_rate_loggers["robot_state"].set_name("log_robot_state_plant_rate")

    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, station.scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 32)
        )

    for name, port in station.outputs.items():
        builder.ExportOutput(port, name)
    for name in EXPORTED_CONTROLLER_PORTS:
        if controller.HasOutputPort(name):
            builder.ExportOutput(controller.GetOutputPort(name), f"controller.{name}")
    builder.ExportOutput(controller.GetOutputPort("desired_state"), "arm.desired_state")
    diagram = builder.Build()
    diagram.set_name(f"tracking[{method}]")
    return TrackingDiagram(
        diagram=diagram,
        plant=plant,
        scene_graph=station.scene_graph,
        model_instance=station.model_instance,
        controller=controller,
        loggers=loggers,
        station=station,
        meshcat_visualizer=visualizer,
        work_cell=station.work_cell,
        plant_rate_loggers=plant_rate_loggers,
    )
