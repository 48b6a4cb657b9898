"""Robot models, resolvable as ``package://rehab_drake/<robot>/<robot>.sdf``.

Each robot lives in its own folder ``rehab_drake/models/<robot>/<robot>.sdf``; its
closed kinematic chains are SDFormat ``drake:ball_constraint`` elements, so a
discrete ``MultibodyPlant`` loads them as constraints.
"""

from pathlib import Path

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

MODELS_DIR = Path(__file__).resolve().parent

#: The robots of the four papers, by the name ``AddRobot`` takes.
ROBOTS = ("lower_limb_pr4", "ankle_3prs", "ets_marse", "hman")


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

    The plant must be discrete (``time_step > 0``): the closed chains are constraints,
    which a continuous plant refuses at the first ``AdvanceTo``.
    """
    url = RobotUrl(name)
    if plant.time_step() <= 0:
        raise ValueError(
            f"AddRobot({name!r}) needs a discrete plant (time_step > 0), "
            f"got time_step={plant.time_step()}"
        )
    parser = ConfigureParser(Parser(plant, prefix) if prefix else Parser(plant))
    instances = parser.AddModels(url=url)
    return instances[0]
