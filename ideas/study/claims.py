"""Claims on a study's seeds, shared by every launcher of one MLflow store, so no two train the same seed.

A claim is one file per (study, environment, configuration, seed) in a folder beside the store
(``<store>.db.claims/``), made by a hard link that fails if the file exists: of two launchers that claim a seed
at the same moment exactly one succeeds. The file names its owner (host and process id). A launcher refreshes
its claims' modification time while it runs and removes them when the job ends or fails to start. A claim expires when
its owner is a process of this host that no longer exists, or, for an owner on another host, when it was not
refreshed for ``ttl`` seconds, so a crashed launcher never blocks a seed for good.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
from collections.abc import Iterable
from pathlib import Path

CLAIM_TTL = 300.0  # seconds without a refresh after which another host's claim has expired
REFRESH_EVERY = 30.0


def claims_folder(tracking_uri: str, fallback: Path) -> Path:
    """Beside a SQLite store (``<file>.claims``), so every launcher of the store shares it; for any other store,
    ``fallback / "claims"`` (launchers on this machine only)."""
    if tracking_uri.startswith("sqlite:///"):
        store = Path(tracking_uri.removeprefix("sqlite:///"))
        return store.with_name(store.name + ".claims")
    return fallback / "claims"


def launcher_id() -> str:
    """``<host>-<pid>``: this launcher, in claim files and log names."""
    return f"{socket.gethostname()}-{os.getpid()}"


class Claims:
    """This launcher's claims in ``folder``."""

    def __init__(self, folder: Path, ttl: float = CLAIM_TTL) -> None:
        self.folder = folder
        self.ttl = ttl
        self.owner = launcher_id()
        self.held: set[Path] = set()
        self._refreshed = time.monotonic()

    def path(self, study: str, env: str, config: str, seed: int) -> Path:
        """The claim file of one seed."""
        return self.folder / study / f"{env}-{config}-seed{seed}.claim"

    def acquire(self, study: str, env: str, config: str, seeds: Iterable[int]) -> tuple[list[int], list[str]]:
        """Claim every seed that no live launcher holds: (the seeds claimed, a line for each one left to another
        launcher)."""
        won, refused = [], []
        for seed in seeds:
            path = self.path(study, env, config, seed)
            owner = self._create(path)
            if owner is None:
                won.append(seed)
            else:
                refused.append(f"{env}-{config} seed {seed} is claimed by launcher {owner}; left to it")
        return won, refused

    def release(self, study: str, env: str, config: str, seeds: Iterable[int]) -> None:
        """Give up the claims on ``seeds``."""
        for seed in seeds:
            path = self.path(study, env, config, seed)
            if path in self.held:
                self.held.discard(path)
                path.unlink(missing_ok=True)

    def refresh(self) -> None:
        """Touch the held claims (at most every ``REFRESH_EVERY`` seconds), so they do not expire."""
        if time.monotonic() - self._refreshed < REFRESH_EVERY:
            return
        self._refreshed = time.monotonic()
        for path in self.held:
            with contextlib.suppress(FileNotFoundError):
                os.utime(path)

    def _create(self, path: Path) -> str | None:
        """Create the claim at ``path`` (replacing an expired one); ``None`` if it is ours now, else its owner.

        The claim is written to a file of its own first and then hard-linked to ``path``: the link fails if
        ``path`` exists, so a claim is never seen half-written.
        """
        path.parent.mkdir(parents=True, exist_ok=True)
        draft = path.with_name(f"{path.name}.{self.owner}")
        draft.write_text(self.owner + "\n")
        try:
            for _ in range(2):
                try:
                    os.link(draft, path)
                except FileExistsError:
                    owner = _owner(path)
                    if owner is not None and not self._expired(path, owner):
                        return owner
                    if _owner(path) == owner:  # still the expired claim: remove it and try once more
                        with contextlib.suppress(FileNotFoundError):
                            path.unlink()
                    continue
                self.held.add(path)
                return None
            return _owner(path) or "unknown"
        finally:
            draft.unlink(missing_ok=True)

    def _expired(self, path: Path, owner: str) -> bool:
        host, _, pid = owner.rpartition("-")
        if host == socket.gethostname() and pid.isdigit():
            return not _alive(int(pid))
        try:
            return time.time() - path.stat().st_mtime > self.ttl
        except FileNotFoundError:
            return True


def _owner(path: Path) -> str | None:
    try:
        return path.read_text().strip() or None
    except FileNotFoundError:
        return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
