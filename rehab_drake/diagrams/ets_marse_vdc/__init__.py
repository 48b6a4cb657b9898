"""Paper 002's experiments on the ETS-MARSE (sections 4-5, Figs. 10-15) with virtual
decomposition control as the inner loop, and the controller comparison of its section 1.

    planner (eq. 22) -> [q_d; qdot_d] -> [JointAdmittance (eqs. 25-27) <- sensor wrench]
        -> [VirtualWalls (Figs. 7-9)] -> SafetySupervisor -> VDC (1 ms, eqs. 1-20) -> plant
        (applied generalized force); the user's arm (``limbs.arm_mass``) in the plant's
        context; sensor faults (``faults``) between the sensor and its consumers

The diagram is the robot's station (plant, user, sensor, supervisor) and paper 002's
controller (planner, admittance, walls, inner loop), joined by port name alone
(``MakeEtsMarseVdcStation``, ``MakeEtsMarseVdcController``; ``diagram`` says where the seam
runs and why).

Scenarios (``VARIANTS``): ``ets_marse_vdc.yaml`` (Fig. 10, the passive square), ``_band``
(Figs. 11-13, high and low help with the elastic band), ``_wall_mode1`` (Fig. 14),
``_wall_mode2`` (Fig. 15) and ``_comparison`` (VDC, PID and computed torque over simulated
subjects whose arm masses differ by up to +-30 %). ``rehab-drake faults ets-marse-vdc``
runs the fault matrix on a short wall test (``EtsFaultHooks``).
"""

from rehab_drake.diagrams.ets_marse_vdc.diagram import (
    EtsMarseVdcController,
    EtsMarseVdcDiagram,
    EtsMarseVdcStation,
    MakeEtsMarseVdcController,
    MakeEtsMarseVdcDiagram,
    MakeEtsMarseVdcStation,
    NominalPlantContext,
    UserScript,
)
from rehab_drake.diagrams.ets_marse_vdc.faults import EtsFaultHooks
from rehab_drake.diagrams.ets_marse_vdc.figures import WriteEtsMarseVdcFigures
from rehab_drake.diagrams.ets_marse_vdc.metrics import (
    EtsMarseVdcMetrics,
    EtsMarseVdcRuns,
    FormatComparisonTable,
    FormatEtsMarseVdcSummary,
    MeasureEtsMarseVdc,
)
from rehab_drake.diagrams.ets_marse_vdc.run import (
    ComparisonSubjects,
    RunEtsMarseVdc,
    RunEtsMarseVdcOnce,
)
from rehab_drake.diagrams.ets_marse_vdc.scenario import (
    CONTROLLERS,
    EXPERIMENTS,
    SCENARIO_FILE,
    VARIANTS,
    BandConfig,
    ComparisonParams,
    EtsMarseVdcScenario,
    LoadEtsMarseVdcScenario,
    SquareParams,
    UserForceConfig,
    VdcGains,
    WallTestParams,
)
from rehab_drake.diagrams.registry import Experiment
from rehab_drake.systems import (
    TaskWrench,
)

__all__ = [
    "CONTROLLERS",
    "EXPERIMENTS",
    "SCENARIO_FILE",
    "VARIANTS",
    "BandConfig",
    "ComparisonParams",
    "ComparisonSubjects",
    "EtsFaultHooks",
    "EtsMarseVdcController",
    "EtsMarseVdcDiagram",
    "EtsMarseVdcMetrics",
    "EtsMarseVdcRuns",
    "EtsMarseVdcScenario",
    "EtsMarseVdcStation",
    "FormatComparisonTable",
    "FormatEtsMarseVdcSummary",
    "LoadEtsMarseVdcScenario",
    "MakeEtsMarseVdcController",
    "MakeEtsMarseVdcDiagram",
    "MakeEtsMarseVdcStation",
    "MeasureEtsMarseVdc",
    "NominalPlantContext",
    "RunEtsMarseVdc",
    "RunEtsMarseVdcOnce",
    "SquareParams",
    "TaskWrench",
    "UserForceConfig",
    "UserScript",
    "VdcGains",
    "WallTestParams",
    "WriteEtsMarseVdcFigures",
]


def EtsMarseVdcTag(scenario) -> str:
    """The experiment's files' suffix: ``passive``, ``band``, ``comparison``,
    ``walls_mode1`` or ``walls_mode2`` (the variants share ``out/ets_marse/``)."""
    return scenario.experiment if scenario.experiment != "walls" else f"walls_mode{scenario.walls.mode}"


def EtsMarseVdcRecords(scenario) -> bool:
    """Only the wall test is recorded (the square runs' motion is the figures')."""
    return scenario.experiment == "walls"


EXPERIMENT = Experiment(
    name="ets-marse-vdc",
    title="paper 002 on the ETS-MARSE: VDC, admittance-modified trajectories, virtual walls",
    scenario_file=SCENARIO_FILE,
    loader=LoadEtsMarseVdcScenario,
    run=RunEtsMarseVdc,
    measure=MeasureEtsMarseVdc,
    write_figures=WriteEtsMarseVdcFigures,
    summary=FormatEtsMarseVdcSummary,
    folder="ets_marse",
    tag=EtsMarseVdcTag,
    records=EtsMarseVdcRecords,
    faults=EtsFaultHooks(),
)
