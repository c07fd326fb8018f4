"""Model files shipped with coupled-dmp (SDFormat, model directives, ``package.xml``).

The folder is registered with Drake's ``PackageMap`` under the package name ``coupled_dmp``, so
``package://coupled_dmp/iiwa14.sdf`` resolves to the file beside this module.
"""

from pathlib import Path

MODELS_DIR: Path = Path(__file__).resolve().parent
PACKAGE_NAME: str = "coupled_dmp"
#: Joints of one iiwa 14 arm (``iiwa14.sdf``: iiwa_joint_1 .. iiwa_joint_7).
NUM_ARM_JOINTS: int = 7


def package_xml_path() -> Path:
    """Path of the ``package.xml`` that names this folder ``coupled_dmp`` for Drake."""
    return MODELS_DIR / "package.xml"
