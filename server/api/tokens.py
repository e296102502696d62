"""/me, /tokens and /users: who is signed in, their tokens; the admin's view of everyone's."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response
from sqlalchemy import select

from server import auth
from server.db import User
from server.deps import AdminDep, ServicesDep, UserDep
from server.jobs import ApiError
from server.schemas import ErrorResponse, Me, TokenCreate, TokenCreated, TokenPublic, UserUpdate

router = APIRouter(tags=["tokens"])
ERRORS = {401: {"model": ErrorResponse}, 403: {"model": ErrorResponse},
          404: {"model": ErrorResponse}}


@router.get("/me", response_model=Me, responses=ERRORS)
def me(services: ServicesDep, user: UserDep):
    """The signed-in user: name, role, stored bytes and storage quota."""
    return {"name": user.name, "is_admin": user.is_admin, **services.jobs.usage(user)}


@router.get("/tokens", response_model=list[TokenPublic], responses=ERRORS)
def list_tokens(services: ServicesDep, user: UserDep, all: bool = False):
    """The caller's tokens (never the secrets); an admin with ``all=true``: everyone's."""
    if all and not user.is_admin:
        raise ApiError(403, "all=true needs the admin role")
    return auth.tokens(services.db, None if all else user)


@router.post("/tokens", status_code=201, response_model=TokenCreated, responses=ERRORS)
def create_token(body: TokenCreate, services: ServicesDep, user: UserDep):
    """A new token for the caller (an admin may name another ``user``). The answer is the only
    time the token is shown."""
    name = body.user or user.name
    if name != user.name and not user.is_admin:
        raise ApiError(403, "only an admin creates tokens for other users")
    token, public = auth.issue_token(services.db, name, body.label)
    return {**public, "token": token}


@router.delete("/tokens/{token_id}", status_code=204, responses=ERRORS)
def revoke_token(token_id: Annotated[int, Path(ge=1, le=2**31)], services: ServicesDep,
                 user: UserDep):
    """Revoke one of the caller's tokens (an admin: anyone's)."""
    if not auth.revoke_token(services.db, token_id, None if user.is_admin else user):
        raise ApiError(404, "no such token")
    return Response(status_code=204)


@router.patch("/users/{name}", response_model=Me, responses=ERRORS)
def update_user(name: str, body: UserUpdate, services: ServicesDep, admin: AdminDep):
    """Admins: give or take the admin role, set a user's storage quota (null: the default)."""
    with services.db.session() as s, s.begin():
        target = s.scalar(select(User).where(User.name == name))
        if target is None:
            raise ApiError(404, f"no user {name!r}")
        for key, value in body.model_dump(exclude_unset=True).items():
            setattr(target, key, value)
    return {"name": target.name, "is_admin": target.is_admin, **services.jobs.usage(target)}
