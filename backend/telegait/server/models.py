"""Every table of the service, imported once so Alembic and tests see the whole metadata."""

from telegait.server.accounts.models import ApiKey, Clinic, User, UserSession
from telegait.server.analyses.models import Analysis, Correction, SubjectModel
from telegait.server.audit.models import AuditEvent
from telegait.server.core.db import Base
from telegait.server.devices.models import Device, PairingCode
from telegait.server.jobs.models import Job
from telegait.server.patients.models import Patient, PatientNote, Prescription
from telegait.server.recordings.models import Recording, RecordingPart, Scene

__all__ = [
    "Analysis", "ApiKey", "AuditEvent", "Base", "Clinic", "Correction", "Device", "Job",
    "PairingCode", "Patient", "PatientNote", "Prescription", "Recording", "RecordingPart", "Scene",
    "SubjectModel", "User", "UserSession",
]  # fmt: skip
