"""The executables of ``qc_bringup`` (``ros2 run qc_bringup ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

sil = lazy_main('qc_bringup.sil')
study = lazy_main('qc_bringup.study')
