"""Issue 14: studies (many jobs from one base case) and their members' measurements.

Revision ID: 0003
Revises: 0002
"""

import sqlalchemy as sa
from alembic import op

revision = "0003"
down_revision = "0002"
branch_labels = None
depends_on = None


def upgrade() -> None:
    op.create_table(
        "studies",
        sa.Column("id", sa.String(36), primary_key=True),
        sa.Column("user_id", sa.Integer, sa.ForeignKey("users.id"), nullable=False),
        sa.Column("name", sa.String(80), nullable=False, server_default=""),
        sa.Column("spec_json", sa.Text, nullable=False),
        sa.Column("backend", sa.String(8), nullable=False, server_default="cpu"),
        sa.Column("n_members", sa.Integer, nullable=False, server_default="0"),
        sa.Column("cancel_requested", sa.Boolean, nullable=False, server_default=sa.false()),
        sa.Column("created_at", sa.DateTime, nullable=False),
        sa.Column("finished_at", sa.DateTime, nullable=True),
        sa.Column("table", sa.JSON, nullable=True))
    op.create_index("ix_studies_user_id", "studies", ["user_id"])
    op.create_index("ix_studies_created_at", "studies", ["created_at"])
    with op.batch_alter_table("jobs") as t:
        t.add_column(sa.Column("study_id", sa.String(36), nullable=True))
        t.add_column(sa.Column("study_index", sa.Integer, nullable=True))
        t.add_column(sa.Column("metrics", sa.JSON, nullable=True))
        t.create_index("ix_jobs_study_id", ["study_id"])
        t.create_foreign_key("fk_jobs_study_id", "studies", ["study_id"], ["id"])


def downgrade() -> None:
    with op.batch_alter_table("jobs") as t:
        t.drop_constraint("fk_jobs_study_id", type_="foreignkey")
        t.drop_index("ix_jobs_study_id")
        for c in ("metrics", "study_index", "study_id"):
            t.drop_column(c)
    op.drop_table("studies")
