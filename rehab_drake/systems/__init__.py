"""Every rehab_drake LeafSystem and its parameters dataclass.

``from rehab_drake.systems import ReversibleDmp`` and so on.

Naming rule for methods on systems: Drake's PascalCase, as Drake's own systems name theirs
(``SetRandomContext``, ``GetMyContextFromRoot``): a verb first, ``Set...``/``Get...``
for what a method writes into or reads from a Context (``ReversibleDmp.SetState``,
``SetGains``, ``GetFaultCount``, ``GetSaturationCount``), ``Is...`` for a question
(``ForceTorqueSensor.IsTareDone``). Read-only facts of the system itself, fixed at
construction, are snake_case properties (``params``, ``model``, ``gmr``). Module-level
numerical functions follow scikit-learn and numpy (``nu_law``); functions that build or add
Drake objects are PascalCase (``AddForceTorqueSensor``).
"""

from rehab_drake.systems.adaptive_impedance import (
    AdaptiveImpedanceController,
    AdaptiveImpedanceParams,
    lyapunov_function,
)
from rehab_drake.systems.canonical import CanonicalSystem, PhaseStep, phase_stop_nu
from rehab_drake.systems.dmp import PhaseStoppingDmp, PhaseStoppingDmpParams
from rehab_drake.systems.emergency_stop import SoftEmergencyStop, SoftEmergencyStopParams
from rehab_drake.systems.fault_injection import (
    FAULT_TYPES,
    AddSensorFaults,
    FaultRow,
    SensorFault,
    SensorFaultInjector,
)
from rehab_drake.systems.force_profile import DesiredForceProfile, DesiredForceProfile_
from rehab_drake.systems.force_sensing import (
    AddForceTorqueSensor,
    ForceTorqueSensor,
    ForceTorqueSensorParams,
    RepresentativeForce,
    RepresentativeForce_,
    RepresentativeForceOf,
    SensorTare,
    WeldWrench,
)
from rehab_drake.systems.gmr_gate import GateParams, GmrZScoreGate, nu_law
from rehab_drake.systems.ilc import IlcOffsetMemory, IlcOffsetParams
from rehab_drake.systems.joint_admittance import JointAdmittance, JointAdmittanceParams
from rehab_drake.systems.joint_control import (
    PAPER_001_TABLE2,
    AddAnkle3PrsJointControl,
    AddJointPid,
    Ankle3PrsJointControlParams,
    CalcJointTrackingStatistics,
    JointGains,
    JointPidIntegral,
    JointPidParams,
    JointTrackingStatistics,
)
from rehab_drake.systems.path_frame import CirclePath, PathFrame, PathFrameParams
from rehab_drake.systems.path_learner import (
    PAPER_003_DESIRED_FORCES,
    PathLearnerParams,
    PathTrajectoryLearner,
)
from rehab_drake.systems.rdmp import RdmpParams, ReversibleDmp
from rehab_drake.systems.safety_supervisor import (
    BODY_REGION_LIMITS,
    AddSafetyButtons,
    AddSafetyStatusDisplay,
    AddWrenchSupervisor,
    SafetySupervisor,
    SafetySupervisorParams,
    StopReason,
)
from rehab_drake.systems.supervised_acceleration import SupervisedAcceleration
from rehab_drake.systems.task_wrench import TaskWrench
from rehab_drake.systems.vdc import TrueParameters, VdcParams, VirtualDecompositionController
from rehab_drake.systems.virtual_wall import (
    PHASE_FREE,
    PHASE_RETURNING,
    PHASE_STOPPED,
    PHASE_WAITING,
    VirtualWall,
    VirtualWalls,
    VirtualWallsParams,
)
from rehab_drake.systems.workspace_command import Ankle3PrsWorkspaceCommand, Ankle3PrsWorkspaceCommandParams

__all__ = [
    "BODY_REGION_LIMITS",
    "FAULT_TYPES",
    "PAPER_001_TABLE2",
    "PAPER_003_DESIRED_FORCES",
    "PHASE_FREE",
    "PHASE_RETURNING",
    "PHASE_STOPPED",
    "PHASE_WAITING",
    "AdaptiveImpedanceController",
    "AdaptiveImpedanceParams",
    "AddAnkle3PrsJointControl",
    "AddForceTorqueSensor",
    "AddJointPid",
    "AddSafetyButtons",
    "AddSafetyStatusDisplay",
    "AddSensorFaults",
    "AddWrenchSupervisor",
    "Ankle3PrsJointControlParams",
    "Ankle3PrsWorkspaceCommand",
    "Ankle3PrsWorkspaceCommandParams",
    "CalcJointTrackingStatistics",
    "CanonicalSystem",
    "CirclePath",
    "DesiredForceProfile",
    "DesiredForceProfile_",
    "FaultRow",
    "ForceTorqueSensor",
    "ForceTorqueSensorParams",
    "GateParams",
    "GmrZScoreGate",
    "IlcOffsetMemory",
    "IlcOffsetParams",
    "JointAdmittance",
    "JointAdmittanceParams",
    "JointGains",
    "JointPidIntegral",
    "JointPidParams",
    "JointTrackingStatistics",
    "PathFrame",
    "PathFrameParams",
    "PathLearnerParams",
    "PathTrajectoryLearner",
    "PhaseStep",
    "PhaseStoppingDmp",
    "PhaseStoppingDmpParams",
    "RdmpParams",
    "RepresentativeForce",
    "RepresentativeForceOf",
    "RepresentativeForce_",
    "ReversibleDmp",
    "SafetySupervisor",
    "SafetySupervisorParams",
    "SensorFault",
    "SensorFaultInjector",
    "SensorTare",
    "SoftEmergencyStop",
    "SoftEmergencyStopParams",
    "StopReason",
    "SupervisedAcceleration",
    "TaskWrench",
    "TrueParameters",
    "VdcParams",
    "VirtualDecompositionController",
    "VirtualWall",
    "VirtualWalls",
    "VirtualWallsParams",
    "WeldWrench",
    "lyapunov_function",
    "nu_law",
    "phase_stop_nu",
]
