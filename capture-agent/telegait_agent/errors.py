"""The agent's errors: each carries a message a patient can act on."""

from __future__ import annotations


class AgentError(Exception):
    """Base of the agent's errors; ``str(exc)`` is shown to the patient as is."""


class NotPairedError(AgentError):
    def __init__(self) -> None:
        super().__init__(
            "This computer is not paired with your clinic yet. Ask your clinic for a pairing "
            "code, then run: telegait-agent pair CODE --server URL"
        )


class TokenRevokedError(AgentError):
    """The service answered 401: the device token is no longer valid."""

    def __init__(self) -> None:
        super().__init__(
            "Your clinic has disconnected this computer (its access was withdrawn). Your "
            "recordings are kept safely here. Ask your clinic for a new pairing code, then run: "
            "telegait-agent pair CODE --server URL"
        )


class DiskFullError(AgentError):
    def __init__(self, where: str) -> None:
        super().__init__(
            f"The disk is full ({where}). Free some space (empty the recycle bin or delete "
            "large files you do not need) and try again. Nothing already saved was lost."
        )


class SourceUnavailableError(AgentError):
    """The camera (or its library) cannot be used."""
