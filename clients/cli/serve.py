"""``cassia serve``: run the service (uvicorn) on the embedded knowledge base."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from clients.cli.paths import directory_problem


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "serve", help="run the HTTP service",
        description="Run the Cassia service. Settings come from CASSIA_* environment variables; "
                    "the options below override them.")
    parser.add_argument("--host", help="address to bind (default: CASSIA_HOST or 127.0.0.1)")
    parser.add_argument("--port", type=int, help="port (default: CASSIA_PORT or 8000)")
    parser.add_argument("--data", type=Path, metavar="DIR",
                        help="knowledge-base directory (default: CASSIA_DATA_DIR or ./data)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import uvicorn
    from pydantic import ValidationError

    from server.app import create_app
    from server.auth import ensure_api_token
    from server.lifespan import DataDirInUse, data_dir_lock
    from server.settings import Settings

    overrides = {k: v for k, v in (("host", args.host), ("port", args.port),
                                   ("data_dir", args.data)) if v is not None}
    try:
        settings = Settings(**overrides)
    except ValidationError as exc:
        problems = "; ".join(f"{'.'.join(map(str, e['loc']))}: {e['msg']}" for e in exc.errors())
        print(f"cassia serve: bad setting: {problems}", file=sys.stderr)
        return 2
    if why := directory_problem(Path(settings.data_dir)):
        print(f"cassia serve: --data {settings.data_dir}: {why}", file=sys.stderr)
        return 2
    try:
        with data_dir_lock(settings):
            pass  # a probe: the service's lifespan holds the lock for its lifetime
        token, token_file = ensure_api_token(settings)
    except DataDirInUse as exc:
        # Refused here in one line: refused in the lifespan, uvicorn logs a traceback first.
        print(f"cassia serve: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"cassia serve: cannot keep the API token in {settings.data_dir}: {exc}",
              file=sys.stderr)
        return 1
    settings = settings.model_copy(update={"api_token": token})
    if token_file is not None:
        # Where the token is, never the token itself.
        print(f"cassia serve: writes need the bearer token in {token_file.resolve()}", flush=True)
    print(f"cassia serve: http://{settings.host}:{settings.port}/docs", flush=True)
    # h11, not httptools: uvicorn's httptools protocol drops the body of any request that
    # offers an upgrade it declines (Kludex/uvicorn#2722), and Java's HttpClient offers h2c
    # on every new connection, so Apache Jena's POSTed queries, updates and graphs arrived
    # empty (400 "syntax error at line 1, column 1" or "Invalid HTTP request received").
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port, http="h11")
    return 0
