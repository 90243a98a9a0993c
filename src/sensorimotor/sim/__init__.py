"""Scene and sensor simulators: each emits what a real sensor would, plus ground truth.

Import the simulator you need from its module (``sensorimotor.sim.chessboard``,
``sensorimotor.sim.cables``, ``sensorimotor.sim.grasp_scenes``, ``sensorimotor.sim.darts``,
``sensorimotor.sim.worlds``); this package itself imports nothing heavy.
"""

__all__: list[str] = []
