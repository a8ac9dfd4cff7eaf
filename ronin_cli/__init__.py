"""ronin_cli: the torch-free runtime of the RoNIN inertial navigation toolkit.

Data flows one way: phone log -> reader -> ImuLog -> resample -> frame normalisation -> network
(ONNX) or baseline -> velocities -> integration -> trajectory -> writers / metrics / plots.
"""

__version__ = "0.11.0"

from ronin_cli.errors import RoninError  # noqa: E402
from ronin_cli.imulog import GroundTruth, ImuLog  # noqa: E402

__all__ = ["GroundTruth", "ImuLog", "RoninError", "__version__"]
