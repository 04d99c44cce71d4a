"""The executables of ``qc_bag`` (``ros2 run qc_bag ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

record = lazy_main('qc_bag.record')
reindex = lazy_main('qc_bag.reindex')
replay = lazy_main('qc_bag.replay')
