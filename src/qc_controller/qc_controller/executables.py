"""The executables of ``qc_controller`` (``ros2 run qc_controller ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

controller = lazy_main('qc_controller.controller_node')
