"""Typed FastAPI dependencies: the services of the running app and the calling user."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Header, Request

from server.auth import user_for_token
from server.db import User
from server.jobs import ApiError
from server.services import Services


def get_services(request: Request) -> Services:
    return request.app.state.services


ServicesDep = Annotated[Services, Depends(get_services)]


def current_user(services: ServicesDep,
                 authorization: Annotated[str | None, Header()] = None,
                 x_api_token: Annotated[str | None, Header()] = None) -> User:
    token = x_api_token
    if authorization:
        scheme, _, value = authorization.partition(" ")
        token = value.strip() if scheme.lower() == "bearer" else None
    user = user_for_token(services.db, token or "")
    if user is None:
        raise ApiError(401, "a valid API token is required (Authorization: Bearer <token>; "
                            "create one with `sph token create --user NAME`)")
    return user


UserDep = Annotated[User, Depends(current_user)]


def admin_user(user: UserDep) -> User:
    if not user.is_admin:
        raise ApiError(403, "this needs the admin role (the server's operator)")
    return user


AdminDep = Annotated[User, Depends(admin_user)]
