"""Scene calibration cached per home set-up; report revisions of clinicians' corrections

Revision ID: c8c85783bd71
Revises: 015439cb7aec
Create Date: 2026-12-13 00:11:02.246145
"""

from __future__ import annotations

import sqlalchemy as sa
from alembic import op

revision = "c8c85783bd71"
down_revision = "015439cb7aec"
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table("analyses", schema=None) as batch_op:
        batch_op.add_column(sa.Column("revision", sa.Integer(), server_default="0", nullable=False))

    with op.batch_alter_table("corrections", schema=None) as batch_op:
        batch_op.add_column(sa.Column("revision", sa.Integer(), server_default="0", nullable=False))

    with op.batch_alter_table("scenes", schema=None) as batch_op:
        batch_op.add_column(sa.Column("calibration", sa.JSON(), nullable=True))
        batch_op.add_column(sa.Column("calibration_error", sa.Text(), nullable=True))
        batch_op.add_column(sa.Column("calibration_version", sa.String(length=40), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("scenes", schema=None) as batch_op:
        batch_op.drop_column("calibration_version")
        batch_op.drop_column("calibration_error")
        batch_op.drop_column("calibration")

    with op.batch_alter_table("corrections", schema=None) as batch_op:
        batch_op.drop_column("revision")

    with op.batch_alter_table("analyses", schema=None) as batch_op:
        batch_op.drop_column("revision")
