"""A local, versioned, offline hub for datasets and checkpoints: ``python -m gpayn_data.hub push|pull|list``.

The hub is a plain directory (``--hub`` / ``$GPAYN_HUB`` / ``$XDG_CACHE_HOME/gpayn/hub``, default
``~/.cache/gpayn/hub``) holding one repository per dataset or checkpoint::

    <hub>/datasets/<ns>/<name>/repo.git   bare git repository: one commit + one annotated tag per push
    <hub>/datasets/<ns>/<name>/hub.json   index: repo_type and, per revision, timestamp, message, files, bytes, commit
    <hub>/models/<ns>/<name>/...          same layout for checkpoints (folders with model.safetensors, config, ...)

Git is only the storage engine (content-addressed, deduplicated across revisions, with integrity checks). It is
driven through plumbing commands with an isolated configuration, no work tree and no filters, so a user's
``.gitattributes``/``.gitignore`` or global git config can never change the bytes that come back. Every push
snapshots the folder's full content (minus scratch like ``images/``, ``.cache/``, ``__pycache__``) as a new,
immutable revision: auto-named ``v1, v2, ...`` or an explicit tag name that must not exist yet. The git tags are the
source of truth; ``hub.json`` is a convenience index that is reconciled with them on read.

Remote mode (thin, not exercised by the offline tests): with ``remote=True`` (``--remote``) and ``$GPAYN_HUB_ENDPOINT``
or ``$HF_ENDPOINT`` set, push goes to that Hugging Face endpoint through ``huggingface_hub`` (``upload_folder`` that
mirrors the folder, then ``create_tag`` with the revision name) and pull through ``snapshot_download``.

CLI exit codes: 0 ok, 2 bad input or refused (one line on stderr), 1 internal error (storage or git failure).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import fnmatch
import getpass
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal

from envs.errors import GpaynError

logger = logging.getLogger("gpayn_data.hub")  # stable name even when run as __main__

RepoType = Literal["dataset", "model"]
REPO_TYPES: tuple[str, ...] = ("dataset", "model")
LATEST = "latest"
ENV_HUB = "GPAYN_HUB"
ENV_ENDPOINTS: tuple[str, ...] = ("GPAYN_HUB_ENDPOINT", "HF_ENDPOINT")
INDEX_NAME = "hub.json"
GIT_DIR_NAME = "repo.git"
INDEX_FORMAT = 1

# Never pushed: LeRobot's pre-encoding frame dump (root ``images/``, as LeRobot's own push ignores it), caches,
# bytecode and nested git metadata. A pattern starting with "/" matches the path from the folder root; any other
# pattern matches a file or directory name at any depth (fnmatch syntax, case-sensitive).
DEFAULT_EXCLUDE: tuple[str, ...] = ("/images", ".cache", "__pycache__", ".git", ".DS_Store")

_REPO_PART = r"[A-Za-z0-9][A-Za-z0-9._-]{0,95}"
_REPO_ID_RE = re.compile(rf"^{_REPO_PART}/{_REPO_PART}$")
_REVISION_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
_AUTO_REVISION_RE = re.compile(r"^v([0-9]+)$")
_RESERVED_REVISIONS = frozenset({"latest", "head", "main"})
_CHUNK = 1 << 20
# Already-compressed or float-dense payloads: deflating them costs most of a push and saves ~nothing, so their
# objects are stored (zlib level 0); everything else (json, csv, text) gets the cheapest real compression.
_STORED_SUFFIXES = frozenset({".mp4", ".mkv", ".webm", ".avi", ".mov", ".parquet", ".arrow", ".png", ".jpg", ".jpeg",
                              ".webp", ".gz", ".zst", ".xz", ".bz2", ".zip", ".npz", ".safetensors", ".pt", ".pth",
                              ".bin", ".ckpt", ".onnx", ".h5", ".hdf5", ".npy", ".tar", ".7z", ".lz4"})


class HubError(GpaynError):
    """A hub request was refused or named something that does not exist; the message says what does."""


class HubStorageError(HubError):
    """The storage engine (git) failed or the hub is corrupt: an internal error, not bad input (CLI exit 1)."""


@dataclass(frozen=True)
class Revision:
    """One immutable snapshot of a repository, as recorded in ``hub.json``."""

    name: str
    commit: str
    timestamp: str  # ISO-8601, UTC
    message: str
    files: int
    total_bytes: int
    source: str = ""
    user: str = ""


@dataclass(frozen=True)
class RepoInfo:
    """A hub repository and its revisions in push order (the last one is ``latest``)."""

    repo_id: str
    repo_type: str
    path: Path
    revisions: tuple[Revision, ...]

    @property
    def latest(self) -> Revision | None:
        return self.revisions[-1] if self.revisions else None


@dataclass(frozen=True)
class _LocalFile:
    rel: str  # posix path relative to the pushed folder
    path: Path
    executable: bool


@dataclass(frozen=True)
class _TreeEntry:
    rel: str
    mode: str
    sha: str
    size: int


# ----------------------------------------------------------------------------------------------------------------
# Names and locations


def hub_root(path: str | os.PathLike[str] | None = None) -> Path:
    """The hub directory: explicit ``path`` (flag) > ``$GPAYN_HUB`` > ``$XDG_CACHE_HOME/gpayn/hub`` (``~/.cache``)."""
    if path is not None and str(path) != "":
        return Path(path).expanduser()
    env = os.environ.get(ENV_HUB)
    if env:
        return Path(env).expanduser()
    cache = os.environ.get("XDG_CACHE_HOME") or str(Path("~/.cache").expanduser())
    return Path(cache) / "gpayn" / "hub"


def validate_repo_id(repo_id: str) -> str:
    """``namespace/name`` with ``[A-Za-z0-9._-]`` (starting alphanumeric, so no ``..`` or hidden dirs)."""
    if not isinstance(repo_id, str) or not _REPO_ID_RE.match(repo_id):
        raise HubError(f"invalid repo id {repo_id!r}: expected 'namespace/name' made of letters, digits, '.', '_' "
                       f"or '-', each part starting with a letter or digit")
    return repo_id


def validate_revision(revision: str) -> str:
    """A revision is a tag name: ``[A-Za-z0-9._-]``, starting alphanumeric, not a reserved word like ``latest``."""
    ok = (isinstance(revision, str) and _REVISION_RE.match(revision) and ".." not in revision
          and not revision.endswith((".", ".lock")) and revision.lower() not in _RESERVED_REVISIONS)
    if not ok:
        raise HubError(f"invalid revision name {revision!r}: expected letters, digits, '.', '_' or '-' (starting with "
                       f"a letter or digit, not ending in '.' or '.lock'), and not one of "
                       f"{', '.join(sorted(_RESERVED_REVISIONS))}")
    return revision


def _validate_repo_type(repo_type: str) -> str:
    if repo_type not in REPO_TYPES:
        raise HubError(f"unknown repo type {repo_type!r}; valid choices: {', '.join(REPO_TYPES)}")
    return repo_type


def resolve(spec: str) -> tuple[str, str]:
    """Split ``"ns/name@v2"`` into ``("ns/name", "v2")``; without ``@`` the revision is ``"latest"``."""
    repo_id, sep, revision = spec.partition("@")
    validate_repo_id(repo_id)
    if not sep:
        return repo_id, LATEST
    if revision != LATEST:
        validate_revision(revision)
    return repo_id, revision


def _repo_dir(root: Path, repo_id: str, repo_type: str) -> Path:
    ns, name = validate_repo_id(repo_id).split("/")
    return root / f"{_validate_repo_type(repo_type)}s" / ns / name


def _now() -> tuple[str, int]:
    now = datetime.now(UTC).replace(microsecond=0)
    return now.isoformat(), int(now.timestamp())


def _human(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.0f} {unit}" if unit == "B" else f"{size:.1f} {unit}"
        size /= 1024
    raise AssertionError("unreachable")


# ----------------------------------------------------------------------------------------------------------------
# Git plumbing


def _git_exe() -> str:
    exe = shutil.which("git")
    if exe is None:
        raise HubError("the local hub stores revisions with git, but no 'git' executable is on PATH; install git")
    return exe


def _git_env(index_file: Path | None = None) -> dict[str, str]:
    """An environment isolated from the caller's git setup (no inherited GIT_DIR, no global/system config)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}
    try:
        user = getpass.getuser()
    except (KeyError, OSError):
        user = "gpayn"
    env.update(GIT_CONFIG_NOSYSTEM="1", GIT_CONFIG_GLOBAL=os.devnull, GIT_TERMINAL_PROMPT="0", LC_ALL="C",
               GIT_AUTHOR_NAME=user, GIT_AUTHOR_EMAIL=f"{user}@gpayn-hub.invalid",
               GIT_COMMITTER_NAME=user, GIT_COMMITTER_EMAIL=f"{user}@gpayn-hub.invalid")
    if index_file is not None:
        env["GIT_INDEX_FILE"] = str(index_file)
    return env


class _Git:
    """Runs git plumbing against one bare repository."""

    def __init__(self, git_dir: Path) -> None:
        self.git_dir = git_dir
        self.exe = _git_exe()

    def cmd(self, *args: str) -> list[str]:
        return [self.exe, f"--git-dir={self.git_dir}", *args]

    def run(self, *args: str, stdin: bytes | None = None, env: dict[str, str] | None = None,
            check: bool = True) -> bytes:
        proc = subprocess.run(self.cmd(*args), input=stdin, capture_output=True, env=env or _git_env())
        if check and proc.returncode != 0:
            err = proc.stderr.decode(errors="replace").strip().splitlines()
            raise HubStorageError(f"git {args[0]} failed in {self.git_dir}: {err[-1] if err else proc.returncode}")
        return proc.stdout

    def init(self) -> None:
        subprocess.run([self.exe, "init", "--bare", "--quiet", str(self.git_dir)], check=True, capture_output=True,
                       env=_git_env())
        self.run("symbolic-ref", "HEAD", "refs/heads/main")  # the linear push history lives on main
        # Datasets and checkpoints are mostly incompressible (parquet, mp4, float weights): cheap zlib, no auto-gc.
        for key, value in (("core.compression", "1"), ("core.looseCompression", "1"), ("pack.compression", "1"),
                           ("gc.auto", "0"), ("core.logAllRefUpdates", "true")):
            self.run("config", key, value)

    def exists(self) -> bool:
        return (self.git_dir / "HEAD").is_file()

    def hash_files(self, paths: Sequence[Path], write: bool, compression: int | None = None) -> list[str]:
        """Blob ids of the files' exact bytes (``--no-filters``), storing them when ``write``."""
        if not paths:
            return []
        level = [] if compression is None else ["-c", f"core.looseCompression={compression}"]
        args = [*level, "hash-object", "--no-filters", "--stdin-paths"] + (["-w"] if write else [])
        # Absolute paths: --stdin-paths would C-unquote a line that starts with '"'.
        out = self.run(*args, stdin=b"".join(os.fsencode(os.path.abspath(p)) + b"\n" for p in paths)).decode().split()
        if len(out) != len(paths):
            raise HubStorageError(f"git hash-object returned {len(out)} ids for {len(paths)} files")
        return out

    def tags(self) -> dict[str, tuple[str, str, str]]:
        """Tag name -> (commit, ISO date, subject) for every tag, in push order.

        Pushes form one linear first-parent history on ``main``, so its order breaks ties between tags created
        within the same second (tag dates have one-second resolution).
        """
        fmt = "%(refname:strip=2)%00%(objectname)%00%(*objectname)%00%(creatordate:iso-strict)%00%(contents:subject)"
        out = self.run("for-each-ref", "--sort=creatordate", f"--format={fmt}", "refs/tags").decode()
        tags: dict[str, tuple[str, str, str]] = {}
        for line in out.splitlines():
            name, obj, peeled, date, subject = line.split("\0")
            tags[name] = (peeled or obj, date, subject)
        chain = self.run("rev-list", "--first-parent", "--reverse", "refs/heads/main", check=False).decode().split()
        position = {commit: i for i, commit in enumerate(chain)}
        order = sorted(tags, key=lambda n: position.get(tags[n][0], len(position)))  # stable: dates among the rest
        return {name: tags[name] for name in order}

    def ls_tree(self, commit: str) -> list[_TreeEntry]:
        out = self.run("ls-tree", "-r", "-l", "-z", "--full-tree", commit)
        entries = []
        for record in out.split(b"\0"):
            if not record:
                continue
            meta, _, path = record.partition(b"\t")
            mode, kind, sha, size = meta.decode().split()
            if kind != "blob" or mode not in ("100644", "100755"):
                raise HubStorageError(f"unexpected {kind} {mode} entry {os.fsdecode(path)!r} in commit {commit}")
            if not size.isdigit():  # ls-tree prints "BAD" when the blob is gone
                raise HubStorageError(f"object {sha} for {os.fsdecode(path)!r} is missing from {self.git_dir}")
            entries.append(_TreeEntry(os.fsdecode(path), mode, sha, int(size)))
        return entries

    @contextlib.contextmanager
    def cat_file(self) -> Iterator[subprocess.Popen[bytes]]:
        proc = subprocess.Popen(self.cmd("cat-file", "--batch"), stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, env=_git_env())
        try:
            yield proc
        finally:
            assert proc.stdin is not None
            proc.stdin.close()
            proc.wait()


def _write_blob(cat: subprocess.Popen[bytes], entry: _TreeEntry, target: Path) -> None:
    """Stream one blob from ``git cat-file --batch`` into ``target`` without holding it in memory."""
    assert cat.stdin is not None and cat.stdout is not None
    cat.stdin.write(entry.sha.encode() + b"\n")
    cat.stdin.flush()
    header = cat.stdout.readline().decode().split()
    if len(header) != 3 or header[1] != "blob" or int(header[2]) != entry.size:
        raise HubStorageError(f"object {entry.sha} for {entry.rel!r} is missing or corrupt in the hub ({header})")
    remaining = entry.size
    with open(target, "wb") as fh:
        while remaining:
            chunk = cat.stdout.read(min(_CHUNK, remaining))
            if not chunk:
                raise HubStorageError(f"truncated object {entry.sha} for {entry.rel!r}")
            fh.write(chunk)
            remaining -= len(chunk)
    cat.stdout.read(1)  # the newline after each object
    if entry.mode == "100755":
        mode = target.stat().st_mode
        target.chmod(mode | ((mode & 0o444) >> 2))


# ----------------------------------------------------------------------------------------------------------------
# Index (hub.json) and locking


@contextlib.contextmanager
def _locked(repo_dir: Path) -> Iterator[None]:
    """Serialise pushes to one repository (two pushes must not both become ``v3``)."""
    repo_dir.mkdir(parents=True, exist_ok=True)
    with open(repo_dir / ".lock", "a+") as fh:
        try:
            import fcntl
        except ImportError:  # not POSIX: no inter-process lock
            yield
            return
        fcntl.flock(fh, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)


def _read_index(repo_dir: Path) -> dict[str, Any]:
    try:
        data = json.loads((repo_dir / INDEX_NAME).read_text())
        return data if isinstance(data, dict) else {}
    except (OSError, ValueError):
        return {}


def _write_index(repo_dir: Path, data: dict[str, Any]) -> None:
    tmp = repo_dir / f".{INDEX_NAME}.tmp"
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    os.replace(tmp, repo_dir / INDEX_NAME)


def _revision_from_dict(d: dict[str, Any]) -> Revision:
    fields = {f.name for f in dataclasses.fields(Revision)}
    return Revision(**{k: v for k, v in d.items() if k in fields})


def _load_revisions(git: _Git, repo_dir: Path) -> list[Revision]:
    """Revisions in push order: ``hub.json`` entries reconciled with the git tags (the tags are the truth)."""
    tags = git.tags()
    known: list[Revision] = []
    listed = _read_index(repo_dir).get("revisions", [])
    for d in listed if isinstance(listed, list) else []:
        try:
            rev = _revision_from_dict(d)
        except (TypeError, AttributeError):
            continue
        if rev.name in tags and tags[rev.name][0] == rev.commit:
            known.append(rev)
        else:
            logger.warning("%s lists revision %r that git does not hold; ignoring it", repo_dir / INDEX_NAME, rev.name)
    seen = {r.name for r in known}
    for name, (commit, date, subject) in tags.items():  # tagged but not indexed (e.g. interrupted push)
        if name not in seen:
            entries = git.ls_tree(commit)
            message = "" if subject == _default_message(name) else subject
            known.append(Revision(name, commit, date, message, len(entries), sum(e.size for e in entries)))
    return known


def _repo_info(root: Path, repo_id: str, repo_type: str) -> RepoInfo | None:
    repo_dir = _repo_dir(root, repo_id, repo_type)
    git = _Git(repo_dir / GIT_DIR_NAME)
    if not git.exists():
        return None
    return RepoInfo(repo_id, repo_type, repo_dir, tuple(_load_revisions(git, repo_dir)))


def _require_repo(root: Path, repo_id: str, repo_type: str) -> RepoInfo:
    info = _repo_info(root, repo_id, repo_type)
    if info is not None and info.revisions:
        return info
    others = [t for t in REPO_TYPES if t != repo_type and (other := _repo_info(root, repo_id, t)) and other.revisions]
    hint = f"; a {others[0]} repo of that name exists (use repo_type/--type {others[0]})" if others else ""
    known = [r.repo_id for r in list_repos(root, repo_type)]
    raise HubError(f"no {repo_type} repo {repo_id!r} in hub {root}{hint}; known {repo_type} repos: "
                   f"{', '.join(known) if known else '(none)'}")


def _pick_revision(info: RepoInfo, revision: str) -> Revision:
    if revision == LATEST:
        assert info.latest is not None
        return info.latest
    for rev in info.revisions:
        if rev.name == revision:
            return rev
    assert info.latest is not None
    raise HubError(f"unknown revision {revision!r} of {info.repo_type} {info.repo_id!r}; known revisions: "
                   f"{', '.join(r.name for r in info.revisions)} (latest {info.latest.name})")


def _default_message(name: str) -> str:
    return f"gpayn hub push {name}"


def _next_auto_name(existing: Iterable[str]) -> str:
    numbers = [int(m.group(1)) for name in existing if (m := _AUTO_REVISION_RE.match(name))]
    return f"v{max(numbers, default=0) + 1}"


# ----------------------------------------------------------------------------------------------------------------
# Local folder scanning


def _excluded(name: str, rel: str, exclude: Sequence[str]) -> bool:
    for pattern in exclude:
        if pattern.startswith("/"):
            if fnmatch.fnmatchcase(rel, pattern[1:]):
                return True
        elif fnmatch.fnmatchcase(name, pattern):
            return True
    return False


def _store_files(git: _Git, files: Sequence[_LocalFile]) -> list[str]:
    """Write every file as a blob (two batches by compressibility) and return the ids in ``files`` order."""
    stored = [i for i, f in enumerate(files) if f.path.suffix.lower() in _STORED_SUFFIXES]
    stored_set = set(stored)
    deflated = [i for i in range(len(files)) if i not in stored_set]
    shas = [""] * len(files)
    for group, level in ((stored, 0), (deflated, 1)):
        for i, sha in zip(group, git.hash_files([files[i].path for i in group], write=True, compression=level),
                          strict=True):
            shas[i] = sha
    return shas


def _scan(local_dir: Path, exclude: Sequence[str]) -> list[_LocalFile]:
    """Every file to snapshot, following symlinks (so an HF-cache snapshot of symlinks pushes real bytes)."""
    files: list[_LocalFile] = []

    def walk(directory: Path, prefix: str, ancestors: frozenset[str]) -> None:
        with os.scandir(directory) as it:
            entries = sorted(it, key=lambda e: e.name)
        for entry in entries:
            rel = prefix + entry.name
            if _excluded(entry.name, rel, exclude):
                continue
            if "\n" in rel or "\r" in rel:
                raise HubError(f"cannot push {rel!r}: file names with line breaks are not supported")
            path = Path(entry.path)
            if entry.is_dir(follow_symlinks=True):
                real = os.path.realpath(path)
                if real in ancestors:
                    raise HubError(f"cannot push {local_dir}: symlink {rel!r} loops back to {real}")
                walk(path, rel + "/", ancestors | {real})
            elif entry.is_file(follow_symlinks=True):
                files.append(_LocalFile(rel, path, bool(path.stat().st_mode & 0o100)))
            else:
                what = "broken symlink" if entry.is_symlink() else "not a regular file"
                raise HubError(f"cannot push {local_dir}: {rel!r} is a {what}")

    walk(local_dir, "", frozenset({os.path.realpath(local_dir)}))
    return files


# ----------------------------------------------------------------------------------------------------------------
# Public API


def push(local_dir: str | os.PathLike[str], repo_id: str, *, repo_type: RepoType = "dataset",
         hub: str | os.PathLike[str] | None = None, message: str | None = None, revision: str | None = None,
         exclude: Sequence[str] = DEFAULT_EXCLUDE, remote: bool = False) -> str:
    """Snapshot ``local_dir`` as a new immutable revision of ``repo_id`` and return its name.

    The revision is ``revision`` if given (refused if it already exists: revisions never change) or the next free
    ``vN``. Files matching ``exclude`` are left out; empty directories are not recorded. With ``remote=True`` and an
    endpoint in ``$GPAYN_HUB_ENDPOINT``/``$HF_ENDPOINT`` the push goes to that Hugging Face endpoint instead.
    """
    validate_repo_id(repo_id)
    _validate_repo_type(repo_type)
    if revision is not None:
        validate_revision(revision)
    src = Path(local_dir).expanduser()
    if not src.is_dir():
        raise HubError(f"cannot push {src}: not a directory")
    if remote:
        return _push_remote(src, repo_id, repo_type, message, revision, exclude)
    t0 = time.perf_counter()
    files = _scan(src, exclude)  # before touching the hub: a refused push leaves nothing behind
    if not files:
        raise HubError(f"cannot push {src}: no files left after excluding {', '.join(exclude)}")
    root = hub_root(hub)
    repo_dir = _repo_dir(root, repo_id, repo_type)
    with _locked(repo_dir):
        git = _Git(repo_dir / GIT_DIR_NAME)
        if not git.exists():
            git.init()
        revisions = _load_revisions(git, repo_dir)
        names = [r.name for r in revisions]
        tag_names = set(git.tags())
        name = revision or _next_auto_name(tag_names)
        if name in tag_names:
            raise HubError(f"revision {name!r} of {repo_type} {repo_id!r} already exists and revisions are immutable; "
                           f"existing: {', '.join(names)}; push under a new name or omit the revision to get "
                           f"{_next_auto_name(tag_names)}")
        shas = _store_files(git, files)
        with tempfile.TemporaryDirectory(dir=repo_dir, prefix=".push-") as tmp:
            env = _git_env(Path(tmp) / "index")
            listing = b"".join(f"{'100755' if f.executable else '100644'} {sha}\t".encode() + os.fsencode(f.rel)
                               + b"\0" for f, sha in zip(files, shas, strict=True))
            git.run("update-index", "--add", "-z", "--index-info", stdin=listing, env=env)
            tree = git.run("write-tree", env=env).decode().strip()
        timestamp, epoch = _now()
        env = _git_env()
        env["GIT_AUTHOR_DATE"] = env["GIT_COMMITTER_DATE"] = f"{epoch} +0000"
        parent = git.run("rev-parse", "--verify", "--quiet", "refs/heads/main", check=False).decode().strip()
        unchanged = bool(parent) and git.run("rev-parse", f"{parent}^{{tree}}").decode().strip() == tree
        text = message or _default_message(name)
        commit = git.run("commit-tree", tree, *(["-p", parent] if parent else []), "-m", text, env=env).decode().strip()
        git.run("tag", "-a", name, "-m", text, commit, env=env)  # fails if the tag exists: immutability backstop
        git.run("update-ref", "-m", f"push {name}", "refs/heads/main", commit, *([parent] if parent else []))
        entries = git.ls_tree(commit)
        rev = Revision(name, commit, timestamp, message or "", len(entries), sum(e.size for e in entries),
                       str(src.resolve()), env["GIT_AUTHOR_NAME"])
        index = {"format": INDEX_FORMAT, "repo_id": repo_id, "repo_type": repo_type,
                 "revisions": [dataclasses.asdict(r) for r in [*revisions, rev]]}
        _write_index(repo_dir, index)
    logger.info("pushed %s %s@%s: %d files, %s in %.2f s%s", repo_type, repo_id, name, rev.files,
                _human(rev.total_bytes), time.perf_counter() - t0, " (content unchanged)" if unchanged else "")
    return name


def pull(repo_id: str, *, revision: str = LATEST, dest: str | os.PathLike[str], repo_type: RepoType = "dataset",
         hub: str | os.PathLike[str] | None = None, overwrite: bool = False, remote: bool = False,
         verify: bool = True) -> Path:
    """Materialise exactly the files of ``repo_id@revision`` into ``dest`` and return ``dest``.

    A non-empty ``dest`` is refused unless ``overwrite``. With ``overwrite``, files of the revision replace those at
    the same paths; files the revision lacks are removed only if they are byte-identical to that path in some
    revision of this repo (left by an earlier pull, so recoverable from the hub) -- anything else is kept and logged.
    ``verify`` re-hashes what was written against the stored ids.
    """
    validate_repo_id(repo_id)
    _validate_repo_type(repo_type)
    if revision != LATEST:
        validate_revision(revision)
    target = Path(dest).expanduser()
    if not remote:
        info = _require_repo(hub_root(hub), repo_id, repo_type)
        rev = _pick_revision(info, revision)
    if target.exists() and not target.is_dir():
        raise HubError(f"cannot pull into {target}: it exists and is not a directory")
    existing = sorted(p.name for p in target.iterdir()) if target.is_dir() else []
    if existing and not overwrite:
        raise HubError(f"cannot pull into {target}: not empty ({len(existing)} entries, e.g. {existing[0]!r}); "
                       f"choose an empty/new directory or pass overwrite=True (--overwrite)")
    if remote:
        return _pull_remote(repo_id, repo_type, revision, target)
    t0 = time.perf_counter()
    git = _Git(info.path / GIT_DIR_NAME)
    entries = git.ls_tree(rev.commit)
    if existing:
        _materialise_over(git, info, entries, target)
    else:  # write into a staging dir on the same filesystem, so a failed pull leaves dest absent or empty
        in_place = target.is_dir()  # empty: may be a mount point or a symlink, so fill it rather than replace it
        if not in_place:
            target.parent.mkdir(parents=True, exist_ok=True)
        staging = _mkdir_unique(target if in_place else target.parent, f".{target.name}.pull-")
        try:
            _materialise(git, entries, staging)
            if verify:
                _verify(git, entries, staging)
            if in_place:
                for child in staging.iterdir():
                    os.rename(child, target / child.name)
                staging.rmdir()
            else:
                os.rename(staging, target)
        except BaseException:
            shutil.rmtree(staging, ignore_errors=True)
            raise
    if existing and verify:
        _verify(git, entries, target)
    logger.info("pulled %s %s@%s: %d files, %s into %s in %.2f s", repo_type, repo_id, rev.name, rev.files,
                _human(rev.total_bytes), target, time.perf_counter() - t0)
    return target


def list_repos(hub: str | os.PathLike[str] | None = None, repo_type: RepoType | None = None) -> list[RepoInfo]:
    """Every repository with at least one revision, sorted by type then id."""
    root = hub_root(hub)
    types = REPO_TYPES if repo_type is None else (_validate_repo_type(repo_type),)
    repos: list[RepoInfo] = []
    for kind in types:
        base = root / f"{kind}s"
        if not base.is_dir():
            continue
        for git_dir in sorted(base.glob(f"*/*/{GIT_DIR_NAME}")):
            repo_id = f"{git_dir.parent.parent.name}/{git_dir.parent.name}"
            if not _REPO_ID_RE.match(repo_id):
                continue
            info = _repo_info(root, repo_id, kind)
            if info is not None and info.revisions:
                repos.append(info)
    return repos


def list_revisions(repo_id: str, *, repo_type: RepoType = "dataset",
                   hub: str | os.PathLike[str] | None = None) -> list[Revision]:
    """The revisions of one repository in push order (the last one is ``latest``)."""
    return list(_require_repo(hub_root(hub), repo_id, repo_type).revisions)


# ----------------------------------------------------------------------------------------------------------------
# Pull helpers


def _mkdir_unique(parent: Path, prefix: str) -> Path:
    """Like ``tempfile.mkdtemp`` but with the umask's permissions (the directory becomes the user's ``dest``)."""
    for _ in range(100):
        path = parent / f"{prefix}{os.urandom(4).hex()}"
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue
    raise HubStorageError(f"could not create a staging directory in {parent}")


def _materialise(git: _Git, entries: Sequence[_TreeEntry], root: Path) -> None:
    with git.cat_file() as cat:
        for entry in entries:
            target = root / entry.rel
            target.parent.mkdir(parents=True, exist_ok=True)
            _write_blob(cat, entry, target)


def _materialise_over(git: _Git, info: RepoInfo, entries: Sequence[_TreeEntry], root: Path) -> None:
    """Write ``entries`` into a non-empty ``root`` (overwrite mode), then clear files left by earlier pulls."""
    wanted = {e.rel for e in entries}
    for entry in entries:  # refuse before writing anything if a user directory sits where a file must go
        if (root / entry.rel).is_dir() and not (root / entry.rel).is_symlink():
            raise HubError(f"cannot pull into {root}: {entry.rel!r} is a directory there but a file in the revision")
    with git.cat_file() as cat:
        for entry in entries:
            target = root / entry.rel
            parts = Path(entry.rel).parts
            for i in range(1, len(parts)):  # a file where the revision has a directory is overwritten too
                ancestor = root.joinpath(*parts[:i])
                if ancestor.is_symlink() or (ancestor.exists() and not ancestor.is_dir()):
                    ancestor.unlink()
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = target.with_name(f".{target.name}.pull-tmp")
            _write_blob(cat, entry, tmp)
            if target.is_symlink():
                target.unlink()
            os.replace(tmp, target)
    extra = [(rel, path) for rel, path in _plain_files(root) if rel not in wanted]
    if not extra:
        return
    pulled: set[tuple[str, str]] = set()
    for rev in info.revisions:
        pulled.update((e.rel, e.sha) for e in git.ls_tree(rev.commit))
    kept = []
    for (rel, path), sha in zip(extra, git.hash_files([p for _, p in extra], write=False), strict=True):
        if (rel, sha) in pulled:
            path.unlink()
        else:
            kept.append(rel)
    if kept:
        logger.warning("kept %d file(s) in %s that are not part of this revision, e.g. %r", len(kept), root, kept[0])


def _plain_files(root: Path) -> list[tuple[str, Path]]:
    """Regular files under ``root`` reached without symlinks and outside excluded dirs: the only deletable ones."""
    out = []
    for directory, dirs, names in os.walk(root):
        prefix = Path(directory).relative_to(root).as_posix()
        prefix = "" if prefix == "." else prefix + "/"
        dirs[:] = [d for d in dirs if not _excluded(d, prefix + d, DEFAULT_EXCLUDE)]
        for name in names:
            path = Path(directory, name)
            if not _excluded(name, prefix + name, DEFAULT_EXCLUDE) and not path.is_symlink() and path.is_file():
                out.append((prefix + name, path))
    return out


def _verify(git: _Git, entries: Sequence[_TreeEntry], root: Path) -> None:
    actual = git.hash_files([root / e.rel for e in entries], write=False)
    for entry, sha in zip(entries, actual, strict=True):
        if sha != entry.sha:
            raise HubStorageError(f"{root / entry.rel} does not match the hub's object {entry.sha} after pulling")


# ----------------------------------------------------------------------------------------------------------------
# Remote (Hugging Face) mode: thin and not exercised by the offline tests


def _endpoint() -> str:
    for var in ENV_ENDPOINTS:
        if os.environ.get(var):
            return os.environ[var]
    raise HubError(f"remote mode needs a Hugging Face endpoint in ${' or $'.join(ENV_ENDPOINTS)}; none is set")


def _hf_ignore_patterns(exclude: Sequence[str]) -> list[str]:
    patterns: list[str] = []
    for p in exclude:
        patterns += [p[1:], f"{p[1:]}/*"] if p.startswith("/") else [p, f"*/{p}", f"{p}/*", f"*/{p}/*"]
    return patterns


def _push_remote(src: Path, repo_id: str, repo_type: str, message: str | None, revision: str | None,
                 exclude: Sequence[str]) -> str:
    from huggingface_hub import HfApi

    endpoint = _endpoint()
    api = HfApi(endpoint=endpoint)
    api.create_repo(repo_id, repo_type=repo_type, exist_ok=True)
    tags = {t.name for t in api.list_repo_refs(repo_id, repo_type=repo_type).tags}
    name = revision or _next_auto_name(tags)
    if name in tags:
        raise HubError(f"revision {name!r} of {repo_type} {repo_id!r} already exists at {endpoint}; existing: "
                       f"{', '.join(sorted(tags))}")
    text = message or _default_message(name)
    # delete_patterns="*" makes the remote commit mirror the folder (a snapshot), like a local push.
    commit = api.upload_folder(folder_path=src, repo_id=repo_id, repo_type=repo_type, commit_message=text,
                               ignore_patterns=_hf_ignore_patterns(exclude), delete_patterns="*")
    api.create_tag(repo_id, tag=name, revision=commit.oid, tag_message=text, repo_type=repo_type)
    logger.info("pushed %s %s@%s to %s", repo_type, repo_id, name, endpoint)
    return name


def _pull_remote(repo_id: str, repo_type: str, revision: str, target: Path) -> Path:
    from huggingface_hub import snapshot_download

    endpoint = _endpoint()
    path = snapshot_download(repo_id, repo_type=repo_type, revision=None if revision == LATEST else revision,
                             local_dir=target, endpoint=endpoint)
    return Path(path)


# ----------------------------------------------------------------------------------------------------------------
# CLI


class _ArgumentParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit code 2, like every other refusal of this CLI."""

    def error(self, message: str) -> Any:
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def _table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in rows) + "\n"


def _revision_names(revisions: Sequence[Revision], limit: int = 6) -> str:
    names = [r.name for r in revisions]
    return " ".join(names) if len(names) <= limit else "... " + " ".join(names[-limit:])


def _cmd_push(args: argparse.Namespace) -> int:
    repo_id, at = (resolve(args.repo_id) if "@" in args.repo_id else (validate_repo_id(args.repo_id), None))
    if at is not None and args.revision is not None and at != args.revision:
        raise HubError(f"two revisions given: {args.repo_id!r} and --revision {args.revision!r}")
    if at == LATEST:
        raise HubError("'latest' is not a revision name one can push; omit it to get the next vN")
    exclude = (*DEFAULT_EXCLUDE, *args.exclude)
    name = push(args.local_dir, repo_id, repo_type=args.type, hub=args.hub, message=args.message,
                revision=args.revision or at, exclude=exclude, remote=args.remote)
    if args.remote:
        sys.stdout.write(f"pushed {args.type} {repo_id}@{name} to {_endpoint()}\n")
        return 0
    rev = _pick_revision(_require_repo(hub_root(args.hub), repo_id, args.type), name)
    sys.stdout.write(f"pushed {args.type} {repo_id}@{name} ({rev.files} files, {_human(rev.total_bytes)}) "
                     f"to {hub_root(args.hub)}\n")
    return 0


def _cmd_pull(args: argparse.Namespace) -> int:
    repo_id, revision = resolve(args.repo_id)
    dest = pull(repo_id, revision=revision, dest=args.dest, repo_type=args.type, hub=args.hub,
                overwrite=args.overwrite, remote=args.remote)
    if args.remote:
        sys.stdout.write(f"pulled {args.type} {repo_id}@{revision} into {dest}\n")
        return 0
    rev = _pick_revision(_require_repo(hub_root(args.hub), repo_id, args.type), revision)
    sys.stdout.write(f"pulled {args.type} {repo_id}@{rev.name} ({rev.files} files, {_human(rev.total_bytes)}) "
                     f"into {dest}\n")
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    root = hub_root(args.hub)
    if args.repo_id is None:
        repos = list_repos(root, args.type)
        if args.json:
            sys.stdout.write(json.dumps([{"repo_id": r.repo_id, "repo_type": r.repo_type, "path": str(r.path),
                                          "revisions": [dataclasses.asdict(v) for v in r.revisions]}
                                         for r in repos], indent=2) + "\n")
            return 0
        if not repos:
            sys.stdout.write(f"no repos in hub {root}\n")
            return 0
        rows = [["TYPE", "REPO", "REVISIONS", "LATEST", "SIZE", "UPDATED"]]
        rows += [[r.repo_type, r.repo_id, _revision_names(r.revisions), r.latest.name, _human(r.latest.total_bytes),
                  r.latest.timestamp] for r in repos if r.latest is not None]
        sys.stdout.write(_table(rows))
        return 0
    repo_id = validate_repo_id(args.repo_id)
    types = [args.type] if args.type else [t for t in REPO_TYPES if (i := _repo_info(root, repo_id, t)) and i.revisions]
    infos = [_require_repo(root, repo_id, t) for t in (types or ["dataset"])]
    if args.json:
        sys.stdout.write(json.dumps([{"repo_id": i.repo_id, "repo_type": i.repo_type, "path": str(i.path),
                                      "revisions": [dataclasses.asdict(v) for v in i.revisions]} for i in infos],
                                    indent=2) + "\n")
        return 0
    for info in infos:
        sys.stdout.write(f"{info.repo_type} {info.repo_id} ({len(info.revisions)} revisions) in {info.path}\n")
        rows = [["REVISION", "PUSHED", "FILES", "SIZE", "COMMIT", "MESSAGE"]]
        rows += [[r.name + (" (latest)" if r is info.latest else ""), r.timestamp, str(r.files),
                  _human(r.total_bytes), r.commit[:12], r.message] for r in info.revisions]
        sys.stdout.write(_table(rows))
    return 0


def _parser() -> argparse.ArgumentParser:
    ap = _ArgumentParser(prog="python -m gpayn_data.hub", description=__doc__.splitlines()[0])
    ap.add_argument("-v", "--verbose", dest="top_verbose", action="count", default=0, help=argparse.SUPPRESS)
    common = _ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=0, help="log progress (-vv: debug, tracebacks)")
    common.add_argument("--hub", default=None, help=f"hub directory (default ${ENV_HUB} or ~/.cache/gpayn/hub)")
    sub = ap.add_subparsers(dest="command", required=True, help="what to do")

    p = sub.add_parser("push", parents=[common], help="snapshot a folder as a new immutable revision")
    p.add_argument("local_dir", type=Path, help="folder to snapshot (a dataset root or a checkpoint folder)")
    p.add_argument("repo_id", help="namespace/name (namespace/name@REV is the same as --revision REV)")
    p.add_argument("--type", choices=REPO_TYPES, default="dataset", help="dataset (default) or model")
    p.add_argument("--revision", default=None, help="tag name for the new revision (default: next vN)")
    p.add_argument("--message", "-m", default=None, help="note stored with the revision")
    p.add_argument("--exclude", action="append", default=[], metavar="PATTERN",
                   help=f"also leave out matching names ('/x' anchors at the root); always excluded: "
                        f"{' '.join(DEFAULT_EXCLUDE)}")
    p.add_argument("--remote", action="store_true", help="push to $GPAYN_HUB_ENDPOINT/$HF_ENDPOINT instead")
    p.set_defaults(func=_cmd_push)

    p = sub.add_parser("pull", parents=[common], help="materialise one revision into a directory")
    p.add_argument("repo_id", metavar="REPO_ID[@REV]", help="namespace/name, optionally @revision (default latest)")
    p.add_argument("--dest", type=Path, required=True, help="directory to write the revision into")
    p.add_argument("--type", choices=REPO_TYPES, default="dataset", help="dataset (default) or model")
    p.add_argument("--overwrite", action="store_true", help="allow a non-empty --dest")
    p.add_argument("--remote", action="store_true", help="pull from $GPAYN_HUB_ENDPOINT/$HF_ENDPOINT instead")
    p.set_defaults(func=_cmd_pull)

    p = sub.add_parser("list", parents=[common], help="list repos, or the revisions of one repo")
    p.add_argument("repo_id", nargs="?", default=None, help="list this repo's revisions (default: list the repos)")
    p.add_argument("--type", choices=REPO_TYPES, default=None, help="only datasets or only models")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=_cmd_list)
    return ap


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit code (0 ok, 2 bad input/refused, 1 internal error)."""
    ap = _parser()
    try:
        args = ap.parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error
        return int(exc.code) if isinstance(exc.code, int) else 2
    verbose = args.verbose + args.top_verbose
    level = logging.WARNING if verbose == 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args))
    except HubStorageError as exc:
        logger.debug("internal error", exc_info=True)
        sys.stderr.write(f"internal error: {exc}\n")
        return 1
    except GpaynError as exc:
        sys.stderr.write(f"error: {exc}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except Exception as exc:
        logger.debug("internal error", exc_info=True)
        sys.stderr.write(f"internal error: {type(exc).__name__}: {exc} (run with -vv for the traceback)\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
