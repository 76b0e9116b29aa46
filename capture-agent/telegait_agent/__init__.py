"""TeleGait capture agent (runs on the patient's PC).

It depends on the ``telegait`` processing core only. Its commands (pair, calibrate,
record, sync, progress) are the subject of issue #6 and are not built yet.
"""

__version__ = "0.1.0"
