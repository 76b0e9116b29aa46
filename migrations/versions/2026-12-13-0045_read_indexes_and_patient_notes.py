"""Indexes of the dashboard's reads; patients' notes

Revision ID: 5b1f0e7c9a42
Revises: c8c85783bd71
Create Date: 2026-12-13 00:45:00.000000
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

from telegait.server.core.db import UTCDateTime

revision = "5b1f0e7c9a42"
down_revision = "c8c85783bd71"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "patient_notes",
        sa.Column("patient_id", sa.Uuid(), nullable=False),
        sa.Column("author_id", sa.Uuid(), nullable=False),
        sa.Column("text", sa.Text(), nullable=False),
        sa.Column("id", sa.Uuid(), nullable=False),
        sa.Column("created_at", UTCDateTime(), nullable=False),
        sa.ForeignKeyConstraint(
            ["author_id"], ["users.id"], name=op.f("fk_patient_notes_author_id_users")
        ),
        sa.ForeignKeyConstraint(
            ["patient_id"], ["patients.id"], name=op.f("fk_patient_notes_patient_id_patients")
        ),
        sa.PrimaryKeyConstraint("id", name=op.f("pk_patient_notes")),
    )
    with op.batch_alter_table("patient_notes", schema=None) as batch_op:
        batch_op.create_index(
            "ix_patient_notes_patient_created", ["patient_id", "created_at"], unique=False
        )
    with op.batch_alter_table("analyses", schema=None) as batch_op:
        batch_op.create_index(
            "ix_analyses_patient_current_recorded",
            ["patient_id", "current", "recorded_at"],
            unique=False,
        )
    with op.batch_alter_table("recordings", schema=None) as batch_op:
        batch_op.create_index(
            "ix_recordings_patient_kind_recorded", ["patient_id", "kind", "recorded_at"],
            unique=False,
        )  # fmt: skip
    with op.batch_alter_table("patients", schema=None) as batch_op:
        batch_op.create_index(
            "ix_patients_clinic_name", ["clinic_id", "display_name", "id"], unique=False
        )


def downgrade() -> None:
    with op.batch_alter_table("patients", schema=None) as batch_op:
        batch_op.drop_index("ix_patients_clinic_name")
    with op.batch_alter_table("recordings", schema=None) as batch_op:
        batch_op.drop_index("ix_recordings_patient_kind_recorded")
    with op.batch_alter_table("analyses", schema=None) as batch_op:
        batch_op.drop_index("ix_analyses_patient_current_recorded")
    with op.batch_alter_table("patient_notes", schema=None) as batch_op:
        batch_op.drop_index("ix_patient_notes_patient_created")
    op.drop_table("patient_notes")
