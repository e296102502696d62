"""API tokens: opaque random strings, stored as SHA-256 hashes, sent as ``Authorization: Bearer``.

A signed-in user creates, lists and revokes their own tokens (``/api/v1/tokens``, the page's
Tokens view); an admin (the server's operator: ``sph serve`` makes its first user one, ``sph
token create --admin`` others) sees and revokes every user's tokens and creates tokens for any
user. From the server's machine, ``sph token`` does the same on the job database directly.
A user sees and changes only their own jobs; another user's job answers 404 as if it did not
exist.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import secrets

from sqlalchemy import select, update

from server.db import Database, Token, User, now

PREFIX = "sph_"
LAST_USED_EVERY = dt.timedelta(minutes=1)   # a token's last use is recorded at most this often


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode()).hexdigest()


def create_token(db: Database, user_name: str, label: str = "",
                 admin: bool | None = None) -> str:
    """A new token for ``user_name`` (the user is created if new; ``admin`` sets its role)."""
    return issue_token(db, user_name, label, admin)[0]


def issue_token(db: Database, user_name: str, label: str = "",
                admin: bool | None = None) -> tuple[str, dict]:
    """A new token and its public record (see :func:`create_token`)."""
    token = PREFIX + secrets.token_urlsafe(32)
    with db.session() as s, s.begin():
        user = s.scalar(select(User).where(User.name == user_name))
        if user is None:
            user = User(name=user_name, is_admin=bool(admin))
            s.add(user)
            s.flush()
        elif admin is not None:
            user.is_admin = admin
        row = Token(user_id=user.id, token_hash=hash_token(token), label=label)
        s.add(row)
        s.flush()
        public = token_public(row, user.name)
    return token, public


def user_for_token(db: Database, token: str) -> User | None:
    if not token or len(token) > 200:
        return None
    with db.session() as s:
        row = s.execute(select(User, Token).join(Token, Token.user_id == User.id).where(
            Token.token_hash == hash_token(token), Token.revoked.is_(False))).first()
        if row is None:
            return None
        user, tok = row
        if tok.last_used_at is None or now() - tok.last_used_at > LAST_USED_EVERY:
            s.execute(update(Token).where(Token.id == tok.id).values(last_used_at=now()))
            s.commit()
        return user


def tokens(db: Database, user: User | None = None) -> list[dict]:
    """Tokens (never the secrets) of ``user``, or of everyone."""
    q = select(Token, User.name).join(User, Token.user_id == User.id).order_by(Token.id)
    if user is not None:
        q = q.where(Token.user_id == user.id)
    with db.session() as s:
        rows = s.execute(q).all()
    return [token_public(t, name) for t, name in rows]


def token_public(t: Token, user_name: str) -> dict:
    return {"id": t.id, "user": user_name, "label": t.label, "created_at": t.created_at,
            "last_used_at": t.last_used_at, "revoked": t.revoked}


def revoke_token(db: Database, token_id: int, owner: User | None) -> bool:
    """Revoke one token (``owner``'s only, or anyone's when None); False when not found."""
    with db.session() as s, s.begin():
        q = update(Token).where(Token.id == token_id)
        if owner is not None:
            q = q.where(Token.user_id == owner.id)
        return s.execute(q.values(revoked=True)).rowcount == 1


def revoke_user_tokens(db: Database, user_name: str) -> int:
    with db.session() as s, s.begin():
        user = s.scalar(select(User).where(User.name == user_name))
        if user is None:
            return 0
        res = s.execute(update(Token).where(Token.user_id == user.id,
                                            Token.revoked.is_(False)).values(revoked=True))
        return res.rowcount
