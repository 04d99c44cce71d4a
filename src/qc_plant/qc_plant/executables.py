"""The executables of ``qc_plant`` (``ros2 run qc_plant ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

plant = lazy_main('qc_plant.plant_node')
