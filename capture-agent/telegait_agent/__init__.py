"""TeleGait capture agent (runs on the patient's PC).

It depends on the ``telegait`` processing core only (never on the server). Commands:
``pair``, ``calibrate``, ``record``, ``import``, ``simulate``, ``sync``, ``status``,
``progress``; see docs/agent.md.
"""

__version__ = "0.1.0"
