"""Checks of an MLflow tracking store before a run starts: what is wrong with a tracking URI or an experiment,
in one line with the fix (a SQLite file that is damaged, locked, unwritable or not MLflow's; a database without
its driver; a server that does not answer or is not MLflow; Databricks without credentials).

Light to import (no MLflow): the command line is checked before anything heavy starts.
"""

from __future__ import annotations

import os
import sqlite3
import sys
import time
from collections.abc import Callable
from contextlib import closing
from pathlib import Path
from typing import Any

from ideas.failures import first_line
from ideas.writable import unwritable_ancestor

SUPPORTED = (
    "set mlflow.tracking_uri to sqlite:///<file>, http(s)://<server>, a database "
    "(postgresql://, mysql://, mssql://, with its driver) or databricks[://<profile>]"
)
# The databases MLflow keeps runs in (SQLAlchemy dialects); per driver SQLAlchemy imports, its pip package and what
# it calls its connection timeout (seconds), so that checking an unreachable database is bounded.
SQL_SCHEMES = ("postgresql", "mysql", "mssql")
DRIVERS = {
    "psycopg2": ("psycopg2-binary", "connect_timeout"),
    "psycopg": ("psycopg[binary]", "connect_timeout"),
    "mysqldb": ("mysqlclient", "connect_timeout"),
    "pymysql": ("PyMySQL", "connect_timeout"),
    "pyodbc": ("pyodbc", "timeout"),
    "pg8000": ("pg8000", "timeout"),
}
# A locked SQLite store (another process writing) is waited for this long, with a notice every LOCK_NOTICE_S.
LOCK_WAIT_S = 30.0
LOCK_NOTICE_S = 10.0
LOCK_RETRY_S = 0.25


def tracking_uri_problem(uri: str) -> str | None:
    """One line if runs cannot be recorded at ``uri`` (malformed, unwritable, unreachable, not MLflow, locked
    for longer than :data:`LOCK_WAIT_S`), else None."""
    scheme, sep, rest = uri.partition(":")
    dialect = scheme.partition("+")[0]
    if scheme == "databricks":
        return _databricks_problem(uri, rest)
    if not sep or (scheme not in ("sqlite", "file", "http", "https") and dialect not in SQL_SCHEMES):
        return f"mlflow.tracking_uri={uri} is not a tracking URI MLflow knows; {SUPPORTED}"
    if scheme == "sqlite":
        return _sqlite_problem(uri, rest)
    if dialect in SQL_SCHEMES:
        return _database_problem(uri)
    if scheme == "file":
        if os.environ.get("MLFLOW_ALLOW_FILE_STORE", "").lower() != "true":
            return (
                f"mlflow.tracking_uri={uri}: MLflow {_mlflow_version()} refuses its file store (maintenance mode); "
                f"{SUPPORTED} (or set MLFLOW_ALLOW_FILE_STORE=true to use it anyway)"
            )
        return _unwritable(Path(rest.removeprefix("//")), uri)
    return _not_mlflow(uri)


def _sqlite_problem(uri: str, rest: str) -> str | None:
    if not rest.startswith("///") or len(rest) <= 3:
        return f"mlflow.tracking_uri={uri} is malformed (expected sqlite:///<path of the .db file>); {SUPPORTED}"
    if ":memory:" in rest or "mode=memory" in rest:
        return (
            f"mlflow.tracking_uri={uri} is an in-memory database: the run would be lost when the process ends; "
            "use a file, e.g. mlflow.tracking_uri=sqlite:///mlflow.db"
        )
    db = Path(rest[3:])
    return _unwritable(db.parent, uri) or _damaged_store(db, uri)


def _unwritable(folder: Path, uri: str) -> str | None:
    blocker = unwritable_ancestor(folder)
    return None if blocker is None else f"mlflow.tracking_uri={uri}: {blocker} is not a writable folder; {SUPPORTED}"


def experiment_problem(uri: str, experiment: str) -> str | None:
    """One line if MLflow would refuse to log into ``experiment`` at ``uri``: deleted in the SQLite store, or not
    a workspace path on Databricks."""
    if uri.partition(":")[0] == "databricks" and not experiment.startswith("/"):
        return (
            f"mlflow.experiment={experiment}: a Databricks workspace names experiments by their path; "
            f"pass one, e.g. mlflow.experiment=/Users/<you>/{experiment}"
        )
    db = Path(uri.removeprefix("sqlite:///"))
    if not uri.startswith("sqlite:///") or not holds_store(db):
        return None
    query = "SELECT experiment_id, lifecycle_stage FROM experiments WHERE name = ?"
    try:
        row = _read_when_free(db, lambda connection: connection.execute(query, (experiment,)).fetchone())
    except StoreLocked:
        return _locked(db, uri)
    if row is None or row[1] != "deleted":
        return None
    return (
        f"mlflow.experiment={experiment} was deleted in {db}; restore it "
        f"(mlflow experiments restore --experiment-id {row[0]}) or choose another name"
    )


class StoreLocked(Exception):
    """Another process held the SQLite store for longer than :data:`LOCK_WAIT_S`."""


def _read_when_free(db: Path, read: Callable[[sqlite3.Connection], Any]) -> Any:
    """``read(connection)`` on the SQLite file ``db`` (read-only), retried while another process holds it locked,
    for up to :data:`LOCK_WAIT_S` with a notice on stderr every :data:`LOCK_NOTICE_S`.

    Raises:
        StoreLocked: still locked after the wait.
        sqlite3.Error: anything else (not an SQLite file, ...).
    """
    started = time.monotonic()
    noticed = None
    while True:
        try:
            with closing(sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=0.0)) as connection:
                return read(connection)
        except sqlite3.OperationalError as exc:
            if "locked" not in str(exc) and "busy" not in str(exc):
                raise
        waited = time.monotonic() - started
        if waited >= LOCK_WAIT_S:
            raise StoreLocked(str(db))
        if noticed is None or waited - noticed >= LOCK_NOTICE_S:
            noticed = waited
            print(
                f"waiting: tracking: {db} is locked by another process; retrying for up to {LOCK_WAIT_S:g} s "
                f"({waited:.0f} s so far)",
                file=sys.stderr,
                flush=True,
            )
        time.sleep(LOCK_RETRY_S)


def _locked(db: Path, uri: str) -> str:
    return (
        f"mlflow.tracking_uri={uri}: {db} is locked by another process (still after {LOCK_WAIT_S:g} s); "
        "start again once that process is done with it"
    )


def holds_store(db: Path) -> bool:
    """Whether the SQLite file ``db`` exists with content: an empty file (what ``touch`` makes, and what MLflow
    itself creates before its first tables) is a store still to be built, like a missing one."""
    return db.is_file() and db.stat().st_size > 0


def _damaged_store(db: Path, uri: str) -> str | None:
    """One line if the SQLite file ``db`` exists but is no complete MLflow store (e.g. a migration was cut off),
    or stays locked by another process."""
    if not holds_store(db):
        return None
    fix = f"move it away (mv {db} {db}.broken) and start again, or choose another mlflow.tracking_uri"
    try:
        tables, versions = _read_when_free(db, _schema)
    except StoreLocked:
        return _locked(db, uri)
    except sqlite3.Error as exc:
        return f"mlflow.tracking_uri={uri}: {db} is not a readable SQLite store ({exc}); {fix}"
    leftovers = sorted(t for t in tables if t.startswith("_alembic_tmp"))
    if leftovers or "alembic_version" not in tables or versions != 1:
        what = f"an interrupted migration left {leftovers[0]}" if leftovers else "no complete MLflow schema"
        return f"mlflow.tracking_uri={uri}: the store {db} is damaged ({what}); {fix}"
    return None


def _schema(connection: sqlite3.Connection) -> tuple[set[str], int]:
    """The tables of an SQLite store and how many rows its ``alembic_version`` has (0 without tables)."""
    tables = {row[0] for row in connection.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
    versions = connection.execute("SELECT count(*) FROM alembic_version").fetchone()[0] if tables else 0
    return tables, versions


def _database_problem(uri: str) -> str | None:
    """One line if MLflow cannot keep runs in the database at ``uri`` (its driver missing, unreachable)."""
    from sqlalchemy import create_engine
    from sqlalchemy.engine import make_url
    from sqlalchemy.exc import ArgumentError, NoSuchModuleError

    try:
        url = make_url(uri)
        dialect = url.get_dialect()
    except (ArgumentError, NoSuchModuleError, ValueError) as exc:
        return f"mlflow.tracking_uri={uri} is malformed ({first_line(exc, 200)}); {SUPPORTED}"
    shown = url.render_as_string(hide_password=True)
    driver = url.get_driver_name()
    try:
        dialect.import_dbapi()
    except ImportError as exc:
        package = DRIVERS.get(driver, (driver,))[0]
        return f"mlflow.tracking_uri={shown} needs the database driver {driver} ({exc}); pip install {package}"
    timeout = {DRIVERS[driver][1]: 10} if driver in DRIVERS else {}
    try:
        create_engine(url, connect_args=timeout).connect().close()
    except Exception as exc:  # any driver's connection error
        return f"mlflow.tracking_uri={shown} is unreachable ({first_line(exc, 200)}); start the database or {SUPPORTED}"
    return None


def _databricks_problem(uri: str, rest: str) -> str | None:
    """One line if ``databricks`` / ``databricks://<profile>`` has no credentials to use (checked without
    contacting the workspace: MLflow's own calls are bounded by :data:`HTTP_RETRIES`)."""
    if rest and not rest.startswith("//"):
        return f"mlflow.tracking_uri={uri} is malformed (expected databricks or databricks://<profile>); {SUPPORTED}"
    profile = rest.removeprefix("//").partition(":")[0] or None
    if profile is None and os.environ.get("DATABRICKS_HOST") and _databricks_secret_in_env():
        return None
    config = Path(os.environ.get("DATABRICKS_CONFIG_FILE", Path.home() / ".databrickscfg"))
    section = profile or "DEFAULT"
    if section in _config_sections(config):
        return None
    where = f"no profile [{section}] in {config}"
    env = "" if profile else "set DATABRICKS_HOST and DATABRICKS_TOKEN, or "
    return (
        f"mlflow.tracking_uri={uri} has no Databricks credentials ({where}); "
        f"{env}add the profile with databricks configure{' --profile ' + profile if profile else ''}"
    )


def _databricks_secret_in_env() -> bool:
    """Whether the environment holds a Databricks token or OAuth client secret."""
    return bool(os.environ.get("DATABRICKS_TOKEN") or os.environ.get("DATABRICKS_CLIENT_SECRET"))


def _config_sections(path: Path) -> set[str]:
    """The profile names of a ``.databrickscfg`` file (none if it is missing or unreadable)."""
    import configparser

    parser = configparser.ConfigParser()
    try:
        parser.read(path)
    except (configparser.Error, OSError):
        return set()
    return set(parser.sections()) | ({"DEFAULT"} if parser.defaults() else set())


def _mlflow_version() -> str:
    from importlib.metadata import version

    return version("mlflow")


MLFLOW_PROBE = "/api/2.0/mlflow/experiments/search?max_results=1"


def _not_mlflow(uri: str) -> str | None:
    """One line if the server at ``uri`` does not answer, or answers but not as an MLflow tracking server (or
    refuses this user)."""
    import base64
    import json
    import urllib.error
    import urllib.request

    request = urllib.request.Request(uri.rstrip("/") + MLFLOW_PROBE)
    if os.environ.get("MLFLOW_TRACKING_TOKEN"):
        request.add_header("Authorization", f"Bearer {os.environ['MLFLOW_TRACKING_TOKEN']}")
    elif os.environ.get("MLFLOW_TRACKING_USERNAME"):
        user = f"{os.environ['MLFLOW_TRACKING_USERNAME']}:{os.environ.get('MLFLOW_TRACKING_PASSWORD', '')}"
        request.add_header("Authorization", "Basic " + base64.b64encode(user.encode()).decode())
    try:
        with urllib.request.urlopen(request, timeout=10) as response:
            body = response.read()
    except urllib.error.HTTPError as exc:
        if exc.code in (401, 403):
            return (
                f"mlflow.tracking_uri={uri} refused this user (HTTP {exc.code}); set MLFLOW_TRACKING_USERNAME and "
                "MLFLOW_TRACKING_PASSWORD (or MLFLOW_TRACKING_TOKEN)"
            )
        return _not_mlflow_line(uri, f"HTTP {exc.code}")
    except (urllib.error.URLError, OSError, ValueError) as exc:
        return (
            f"mlflow.tracking_uri={uri} is unreachable ({getattr(exc, 'reason', exc)}); start the server or {SUPPORTED}"
        )
    try:
        json.loads(body)
    except ValueError:
        return _not_mlflow_line(uri, "not JSON")
    return None


def _not_mlflow_line(uri: str, answer: str) -> str:
    return (
        f"mlflow.tracking_uri={uri} answers, but is not an MLflow tracking server (GET {MLFLOW_PROBE.split('?')[0]}: "
        f"{answer}); point it at the server started by mlflow server, or {SUPPORTED}"
    )
