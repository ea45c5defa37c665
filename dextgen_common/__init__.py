"""Small leaf utilities every layer uses: atomic file writes, the process-alive check, JSON flags,
the stop signals.

It imports nothing of the project, so ``dextgen_ctrl``, ``retargeting``, ``policies`` and the
command line can all share one copy (``tests/test_layers.py`` keeps it a leaf).
"""

from .files import atomic_path, atomic_write, atomic_write_bytes, atomic_write_text, file_mode, naming_path
from .flags import json_dict
from .processes import pid_alive, process_state
from .signals import STOP_SIGNALS, signal_handlers

__all__ = ["atomic_path", "atomic_write", "atomic_write_bytes", "atomic_write_text", "file_mode", "naming_path",
           "json_dict", "pid_alive", "process_state", "STOP_SIGNALS", "signal_handlers"]
