"""Issue 16: admin role and quotas, token last use, continuations, job tags, parameter changes,
estimates, storage accounting, and the publisher id of stream events (exactly-once replay).

Revision ID: 0002
Revises: 0001
"""

import sqlalchemy as sa
from alembic import op

revision = "0002"
down_revision = "0001"
branch_labels = None
depends_on = None

EMPTY_JSON = sa.text("'{}'")


def upgrade() -> None:
    with op.batch_alter_table("users") as t:
        t.add_column(sa.Column("is_admin", sa.Boolean, nullable=False, server_default=sa.false()))
        t.add_column(sa.Column("quota_bytes", sa.BigInteger, nullable=True))
    with op.batch_alter_table("tokens") as t:
        t.add_column(sa.Column("last_used_at", sa.DateTime, nullable=True))
    with op.batch_alter_table("jobs") as t:
        t.add_column(sa.Column("parent_id", sa.String(36), nullable=True))
        t.add_column(sa.Column("continuation", sa.String(16), nullable=True))
        t.add_column(sa.Column("changes", sa.JSON, nullable=False, server_default=EMPTY_JSON))
        t.add_column(sa.Column("estimate", sa.JSON, nullable=False, server_default=EMPTY_JSON))
        t.add_column(sa.Column("storage_bytes", sa.BigInteger, nullable=False,
                               server_default="0"))
        t.create_index("ix_jobs_parent_id", ["parent_id"])
    with op.batch_alter_table("events") as t:
        t.add_column(sa.Column("source", sa.String(120), nullable=True))
    op.create_table(
        "job_tags",
        sa.Column("job_id", sa.String(36), sa.ForeignKey("jobs.id", ondelete="CASCADE"),
                  primary_key=True),
        sa.Column("tag", sa.String(40), primary_key=True))
    op.create_index("ix_job_tags_tag", "job_tags", ["tag"])


def downgrade() -> None:
    op.drop_table("job_tags")
    with op.batch_alter_table("events") as t:
        t.drop_column("source")
    with op.batch_alter_table("jobs") as t:
        t.drop_index("ix_jobs_parent_id")
        for c in ("storage_bytes", "estimate", "changes", "continuation", "parent_id"):
            t.drop_column(c)
    with op.batch_alter_table("tokens") as t:
        t.drop_column("last_used_at")
    with op.batch_alter_table("users") as t:
        t.drop_column("quota_bytes")
        t.drop_column("is_admin")
