"""Robot models, resolvable as ``package://rehab_drake/<robot>/<robot>.sdf``.

Each robot lives in its own folder ``rehab_drake/models/<robot>/<robot>.sdf``; its
closed kinematic chains are SDFormat ``drake:ball_constraint`` elements, so a
discrete ``MultibodyPlant`` loads them as constraints.
"""

from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant

MODELS_DIR = Path(__file__).resolve().parent

#: The robots of the four papers, by the name ``AddRobot`` takes.
ROBOTS = ("lower_limb_pr4", "ankle_3prs", "ets_marse", "hman")

#: The plant step (s) each robot's experiments use, measured with its limb under the plant's
#: PD (benchmarks/bench_models_*.py): the closed chains stay within 1e-5 m.
#: lower_limb_pr4: 10 ms, 3.8e-6 m with the impaired leg (one step per 100 Hz control
#: sample); ankle_3prs: 2 ms, 3.4e-6 m with the injured ankle (5 ms reaches 2.1e-5 m);
#: ets_marse and hman: 1 ms, under their 1 kHz controllers (no closed chains).
RECOMMENDED_TIME_STEPS = {
    "lower_limb_pr4": 0.01,
    "ankle_3prs": 0.002,
    "ets_marse": 0.001,
    "hman": 0.001,
}


def ConfigureParser(parser: Parser) -> Parser:
    """Registers the ``rehab_drake`` package with ``parser`` and returns it."""
    package_map = parser.package_map()
    if not package_map.Contains("rehab_drake"):
        package_map.AddPackageXml(str(MODELS_DIR / "package.xml"))
    return parser


def RobotUrl(name: str) -> str:
    """The ``package://`` URL of robot ``name`` (one of ``ROBOTS``)."""
    if name not in ROBOTS:
        raise ValueError(f"robot name must be one of {ROBOTS}, got {name!r}")
    return f"package://rehab_drake/{name}/{name}.sdf"


def AddRobot(plant: MultibodyPlant, name: str, prefix: str = ""):
    """Adds robot ``name`` (one of ``ROBOTS``) to ``plant`` and returns its model instance.

    ``prefix`` scopes the model's name (``prefix::name``) so one plant can hold two copies.

    The plant must be discrete (``time_step > 0``) with a SAP-based solver: the closed
    chains are constraints, which a continuous plant refuses at the first ``AdvanceTo`` and
    TAMSI refuses outright. ``RECOMMENDED_TIME_STEPS[name]`` is the step its experiments use.
    """
    url = RobotUrl(name)
    if plant.time_step() <= 0:
        raise ValueError(
            f"AddRobot({name!r}) needs a discrete plant (time_step > 0), got time_step={plant.time_step()}"
        )
    if plant.get_discrete_contact_approximation() == DiscreteContactApproximation.kTamsi:
        raise ValueError(
            f"AddRobot({name!r}) needs a SAP-based discrete solver (discrete contact "
            "approximation 'sap', 'similar' or 'lagged'): TAMSI refuses the closed chains' "
            "constraints and the plant's implicit PD"
        )
    parser = ConfigureParser(Parser(plant, prefix) if prefix else Parser(plant))
    instances = parser.AddModels(url=url)
    return instances[0]
