"""The executables of ``qc_road`` (``ros2 run qc_road ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

road = lazy_main('qc_road.road_node')
