"""Paper 002's experiments on the ETS-MARSE (sections 4-5, Figs. 10-15) with virtual
decomposition control as the inner loop, and the controller comparison of its section 1.

    planner (eq. 22) -> [q_d; qdot_d] -> [JointAdmittance (eqs. 25-27) <- sensor wrench]
        -> [VirtualWalls (Figs. 7-9)] -> SafetySupervisor -> VDC (1 ms, eqs. 1-20) -> plant
        (applied generalized force); the user's arm (``limbs.arm_mass``) in the plant's
        context; sensor faults (``faults``) between the sensor and its consumers

Scenarios (``VARIANTS``): ``ets_marse_vdc.yaml`` (Fig. 10, the passive square), ``_band``
(Figs. 11-13, high and low help with the elastic band), ``_wall_mode1`` (Fig. 14),
``_wall_mode2`` (Fig. 15) and ``_comparison`` (VDC, PID and computed torque over simulated
subjects whose arm masses differ by up to +-30 %). ``rehab-drake faults ets-marse-vdc``
runs the fault matrix on a short wall test (``EtsFaultHooks``).
"""

from rehab_drake.diagrams.ets_marse_vdc.diagram import (
    EtsMarseVdcDiagram,
    MakeEtsMarseVdcDiagram,
    NominalPlantContext,
    TaskWrench,
    UserScript,
)
from rehab_drake.diagrams.ets_marse_vdc.figures import WriteEtsMarseVdcFigures
from rehab_drake.diagrams.ets_marse_vdc.metrics import (
    EtsMarseVdcMetrics,
    EtsMarseVdcRunMetrics,
    FormatComparisonTable,
    FormatEtsMarseVdcSummary,
    MeasureEtsMarseVdc,
)
from rehab_drake.diagrams.ets_marse_vdc.run import (
    ComparisonSubjects,
    EtsFaultHooks,
    RunEtsMarseVdc,
    RunEtsMarseVdcOnce,
    RunEtsMarseVdcToFiles,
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

__all__ = [
    "CONTROLLERS",
    "EXPERIMENTS",
    "SCENARIO_FILE",
    "VARIANTS",
    "BandConfig",
    "ComparisonParams",
    "ComparisonSubjects",
    "EtsFaultHooks",
    "EtsMarseVdcDiagram",
    "EtsMarseVdcMetrics",
    "EtsMarseVdcRunMetrics",
    "EtsMarseVdcScenario",
    "FormatComparisonTable",
    "FormatEtsMarseVdcSummary",
    "LoadEtsMarseVdcScenario",
    "MakeEtsMarseVdcDiagram",
    "MeasureEtsMarseVdc",
    "NominalPlantContext",
    "RunEtsMarseVdc",
    "RunEtsMarseVdcOnce",
    "RunEtsMarseVdcToFiles",
    "SquareParams",
    "TaskWrench",
    "UserForceConfig",
    "UserScript",
    "VdcGains",
    "WallTestParams",
    "WriteEtsMarseVdcFigures",
]

EXPERIMENT = Experiment(
    name="ets-marse-vdc",
    summary="paper 002 on the ETS-MARSE: VDC, admittance-modified trajectories, virtual walls",
    scenario_file=SCENARIO_FILE,
    loader=LoadEtsMarseVdcScenario,
    main=RunEtsMarseVdcToFiles,
    metrics=EtsMarseVdcRunMetrics,
    faults=EtsFaultHooks(),
)
