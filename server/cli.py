"""``sph serve`` (API, web page and one worker on this machine), ``sph token`` and
``sph study`` (:mod:`server.study_cli`).

``sph token`` works on the job database of the server it is pointed at: ``--data DIR`` (the
server's data folder), else ``$SPH_DATABASE_URL`` or ``$SPH_DATA_DIR`` as the server reads them,
else ``./sph-data``. It never creates a database: where none exists it says where it looked
and exits with status 2, so a token always belongs to a server that can check it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path


def _settings(data: str | None):
    if data:
        os.environ["SPH_DATA_DIR"] = str(Path(data).resolve())
    from server.settings import get_settings
    get_settings.cache_clear()
    return get_settings()


def _die_with_parent():
    """In the child: get SIGTERM when the parent dies, however it dies (Linux)."""
    try:
        import ctypes
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def start_worker(queues: str, name: str, env=None) -> subprocess.Popen:
    """A Celery worker process (solo pool: one job at a time, CUDA set up in the process that
    runs it) that ends when ``sph serve`` ends."""
    cmd = [sys.executable, "-m", "celery", "-A", "worker.app", "worker", "-Q", queues,
           "--pool", "solo", "-n", name, "--loglevel", "INFO", "--without-gossip",
           "--without-mingle"]
    return subprocess.Popen(cmd, env={**os.environ, **(env or {})},
                            preexec_fn=_die_with_parent if sys.platform == "linux" else None)


def cmd_serve(args) -> int:
    import uvicorn
    from server.app import create_app
    from server.auth import create_token, tokens
    from server.db import Database
    settings = _settings(args.data)
    db = Database(settings.db_url)
    token_file = settings.data_dir / "local-token.txt"
    if not tokens(db):    # the operator's first user is the admin
        token_file.write_text(create_token(db, "local", "sph serve", admin=True) + "\n")
        token_file.chmod(0o600)
    print(f"data folder: {settings.data_dir.resolve()}")
    if token_file.exists():
        print(f"API token of user 'local' (in {token_file}): {token_file.read_text().strip()}")
    print(f"web page and API: http://{args.host}:{args.port}/  (API docs at /docs)")
    worker = None if args.no_worker else start_worker(settings.cpu_queue, "local@%h")
    # uvicorn re-raises SIGTERM after its shutdown: make that an exit, so the worker is stopped.
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        uvicorn.run(create_app(settings), host=args.host, port=args.port, log_level="info")
    finally:
        if worker is not None:
            worker.send_signal(signal.SIGTERM)
            try:
                worker.wait(30)
            except subprocess.TimeoutExpired:
                worker.kill()
    return 0


def _server_database(data: str | None):
    """The server's job database, or None (with the reason printed) when there is none."""
    from server.db import Database
    from server.migrate import NoDatabase
    from server.settings import Settings
    if data:
        os.environ["SPH_DATA_DIR"] = str(Path(data).resolve())
    settings = Settings()     # not get_settings(): that would create the data folder
    try:
        return Database(settings.db_url, create=False)
    except NoDatabase as exc:
        print(f"error: {exc}. Point at the server's data with --data DIR (its data folder) or "
              "$SPH_DATA_DIR, or at its database with $SPH_DATABASE_URL; `sph serve` creates "
              "one.", file=sys.stderr)
        return None


def cmd_token(args) -> int:
    from server.auth import create_token, revoke_user_tokens, tokens
    if args.action in ("create", "revoke") and not args.user:
        print(f"error: sph token {args.action} needs --user NAME", file=sys.stderr)
        return 2
    db = _server_database(args.data)
    if db is None:
        return 2
    if args.action == "create":
        print(create_token(db, args.user, args.label or "", admin=args.admin or None))
    elif args.action == "list":
        for t in tokens(db):
            used = f"{t['last_used_at']:%Y-%m-%d %H:%M}" if t["last_used_at"] else "never"
            print(f"{t['id']:5d} {t['user']:20s} {t['label']:20s} "
                  f"created {t['created_at']:%Y-%m-%d %H:%M}, last used {used}"
                  + (" (revoked)" if t["revoked"] else ""))
    else:
        print(f"revoked {revoke_user_tokens(db, args.user)} token(s) of {args.user}")
    return 0


def register(sub) -> None:
    from server.study_cli import register as register_study
    register_study(sub)
    s = sub.add_parser("serve", help="run the service on this machine (API, web, one worker)")
    s.add_argument("--data", help="data folder (default $SPH_DATA_DIR or ./sph-data)")
    s.add_argument("--host", default="127.0.0.1")
    s.add_argument("--port", type=int, default=8000)
    s.add_argument("--no-worker", action="store_true", help="API only")
    s.set_defaults(func=cmd_serve)
    t = sub.add_parser("token", help="create, list or revoke API tokens")
    t.add_argument("action", choices=["create", "list", "revoke"])
    t.add_argument("--user")
    t.add_argument("--label")
    t.add_argument("--admin", action="store_true", help="create: give the user the admin role")
    t.add_argument("--data", help="the server's data folder (default $SPH_DATA_DIR, or "
                                  "$SPH_DATABASE_URL, or ./sph-data); never created")
    t.set_defaults(func=cmd_token)
