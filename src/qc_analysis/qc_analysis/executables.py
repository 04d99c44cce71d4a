"""The executables of ``qc_analysis`` (``ros2 run qc_analysis ...``).

Each holds Ctrl-C from its first import on, then imports its module (``qc_common.interrupts``).
"""

from qc_common.interrupts import lazy_main

report = lazy_main('qc_analysis.report')
