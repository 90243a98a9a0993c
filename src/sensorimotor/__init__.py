"""sensorimotor: sensor-based skills for robot arms.

Four skills, each a subpackage, on shared camera geometry:

- :mod:`sensorimotor.cable` -- cable grasp pose from one RGB image,
- :mod:`sensorimotor.graspnet` -- pixel-wise grasp detection network,
- :mod:`sensorimotor.tracking` -- stereo dart tracking and impact prediction,
- :mod:`sensorimotor.planning` -- sensor-based planning for a 2-link arm,

with :mod:`sensorimotor.camera` (pinhole model, rigs, triangulation, calibration),
:mod:`sensorimotor.sim` (simulators that emit what a real sensor emits, plus truth) and
:mod:`sensorimotor.viz` (pictures and the HTML report).

The root package imports nothing heavy, so ``import sensorimotor`` is instant: import the
subpackage you need.
"""

from sensorimotor.errors import InputError

__version__ = "0.1.0"

__all__ = ["InputError", "__version__"]
