"""The executables of ``qc_tuner`` (``ros2 run qc_tuner ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

tuner = lazy_main('qc_tuner.tuner_node')
