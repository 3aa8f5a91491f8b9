"""The parameter-free torques by study-file name (:data:`aerostab.torques.names.TORQUE_NAMES`)."""

from aerostab.torques.aerodynamic import AerodynamicTorque
from aerostab.torques.averaged import AveragedAerodynamicTorque
from aerostab.torques.gravity_gradient import GravityGradientTorque
from aerostab.torques.names import TORQUE_NAMES

#: name → torque class (``environment.torques``); the magnetic ones are built by the study layer.
TORQUES = dict(zip(TORQUE_NAMES, (AerodynamicTorque, GravityGradientTorque, AveragedAerodynamicTorque), strict=True))
