"""The executables of ``qc_live`` (``ros2 run qc_live ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

live = lazy_main('qc_live.live_node')
