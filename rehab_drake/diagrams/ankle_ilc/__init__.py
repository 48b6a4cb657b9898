"""Paper 001 on the 3-PRS ankle robot with the patient's foot (section 5.2): a DMP with
phase stopping, ILC offset memory with admittance feedback, the soft emergency stop.

    plant (robot + foot) -> ForceTorqueSensor [-> SensorFaultInjector] -> DesiredForceProfile
        -> IlcOffsetMemory -> Ankle3PrsWorkspaceCommand -> SoftEmergencyStop
        [-> SafetySupervisor] -> joint control -> plant
    PhaseStoppingDmp -> q_DMP, phase; the force's excess over the threshold slows the phase

The protective-stop supervisor (``scenario.safety``, on by default) watches the sensor and
the joint command and, on a stop, brings the platform to the soft stop's rest pose and
holds the exercise; ``rehab-drake faults ankle-ilc`` runs the fault matrix
(``AnkleIlcFaultHooks``).

Scenarios: ``ankle_ilc.yaml`` (Fig. 10, the default), ``ankle_ilc_heave.yaml`` (Fig. 8),
``ankle_ilc_threshold.yaml`` (Fig. 9), ``ankle_ilc_restore.yaml`` (range restoring),
``ankle_ilc_estop.yaml`` (Figs. 14-15).
"""

from rehab_drake.diagrams.ankle_ilc.diagram import (
    AnkleIlcDiagram,
    ExercisePoses,
    FitAnkleExerciseDmp,
    MakeAnkleIlcDiagram,
)
from rehab_drake.diagrams.ankle_ilc.faults import AnkleIlcFaultHooks
from rehab_drake.diagrams.ankle_ilc.figures import WriteAnkleIlcFigures
from rehab_drake.diagrams.ankle_ilc.metrics import (
    AnkleIlcMetrics,
    FormatAnkleIlcSummary,
    MeasureAnkleIlc,
)
from rehab_drake.diagrams.ankle_ilc.run import RunAnkleIlc
from rehab_drake.diagrams.ankle_ilc.scenario import (
    SCENARIO_FILE,
    VARIANTS,
    AnkleIlcScenario,
    ButtonPress,
    LoadAnkleIlcScenario,
)
from rehab_drake.diagrams.registry import Experiment

__all__ = [
    "SCENARIO_FILE",
    "VARIANTS",
    "AnkleIlcDiagram",
    "AnkleIlcFaultHooks",
    "AnkleIlcMetrics",
    "AnkleIlcScenario",
    "ButtonPress",
    "ExercisePoses",
    "FitAnkleExerciseDmp",
    "FormatAnkleIlcSummary",
    "LoadAnkleIlcScenario",
    "MakeAnkleIlcDiagram",
    "MeasureAnkleIlc",
    "RunAnkleIlc",
    "WriteAnkleIlcFigures",
]

EXPERIMENT = Experiment(
    name="ankle-ilc",
    title="paper 001 on the 3-PRS: phase-stopping DMP, ILC offset memory, soft emergency stop",
    scenario_file=SCENARIO_FILE,
    loader=LoadAnkleIlcScenario,
    run=RunAnkleIlc,
    measure=MeasureAnkleIlc,
    write_figures=WriteAnkleIlcFigures,
    summary=FormatAnkleIlcSummary,
    folder="ankle_ilc",
    faults=AnkleIlcFaultHooks(),
)
