"""A local, versioned, offline hub for datasets and checkpoints: ``python -m gpayn_data.hub push|pull|list``.

The hub is a plain directory (``--hub`` / ``$GPAYN_HUB`` / ``$XDG_CACHE_HOME/gpayn/hub``, default
``~/.cache/gpayn/hub``) holding one bare git repository per dataset or checkpoint::

    <hub>/datasets/<ns>/<name>/repo.git   one commit on ``main`` + one tag per push (the tag is the revision)
    <hub>/models/<ns>/<name>/repo.git     the same for checkpoints (folders with model.safetensors, config, ...)

Git is the storage (content-addressed, deduplicated across revisions, checksummed) and the only index: a listing is
one ``git log`` of ``main``, each commit carrying its revision's tag and ``Files``/``Bytes``/``Source`` trailers. Git
runs with an isolated configuration and an ``info/attributes`` that unsets every filter, so a pushed folder's
``.gitattributes``/``.gitignore`` or the user's git config never change the bytes that come back. A push snapshots
the folder's content (symlinks followed, scratch like ``images/`` or ``.cache/`` left out) as a new revision, the next
``vN`` or a name that must not exist yet: revisions never change. A pull checks one revision out into a staging
directory beside ``dest``, moves it into place and writes ``.gpayn_hub_revision`` (repo, type, revision, commit) at
its root, which ``python -m gpayn_data.inspect`` shows.

Remote mode (thin, not exercised by the offline tests): with ``--remote`` and ``$GPAYN_HUB_ENDPOINT`` or
``$HF_ENDPOINT`` set, push goes to that Hugging Face endpoint through ``huggingface_hub`` (``upload_folder``
mirroring the folder, then ``create_tag``) and pull through ``snapshot_download``.

CLI exit codes: 0 ok, 2 bad input or refused (one line on stderr), 1 internal error (storage or git failure).
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import fcntl
import fnmatch
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from envs.errors import GpaynError

logger = logging.getLogger("gpayn_data.hub")  # stable name even when run as __main__

RepoType = Literal["dataset", "model"]
REPO_TYPES: tuple[str, ...] = ("dataset", "model")
LATEST = "latest"
ENV_HUB = "GPAYN_HUB"
ENV_ENDPOINTS: tuple[str, ...] = ("GPAYN_HUB_ENDPOINT", "HF_ENDPOINT")
REVISION_FILE = ".gpayn_hub_revision"
"""Written at the root of every pull (JSON: repo_id, repo_type, revision, commit, hub); never pushed."""
# Never pushed: LeRobot's pre-encoding frame dump (root ``images/``, which LeRobot's own push skips too), caches,
# bytecode, nested git metadata and a pull's record. "/x" matches the path from the folder root, any other pattern a
# file or directory name at any depth (fnmatch, case-sensitive).
DEFAULT_EXCLUDE: tuple[str, ...] = ("/images", ".cache", "__pycache__", ".git", ".DS_Store", "/" + REVISION_FILE)

_PART = r"[A-Za-z0-9][A-Za-z0-9._-]{0,95}"
_REPO_ID_RE = re.compile(rf"^{_PART}/{_PART}$")
_REVISION_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
_AUTO_RE = re.compile(r"^v([0-9]+)$")
_RESERVED = frozenset({"latest", "head", "main"})
_NO_FILTERS = "* -text -filter -ident -export-ignore -export-subst -working-tree-encoding\n"
_LOG_FORMAT = ("%H%x00%cI%x00%s%x00%an%x00%(trailers:key=Files,valueonly)%x00%(trailers:key=Bytes,valueonly)"
               "%x00%(trailers:key=Source,valueonly)%x00%D%x1e")


class HubError(GpaynError):
    """A hub request was refused or named something that does not exist; the message says what does."""


class HubStorageError(HubError):
    """Git failed or the hub is corrupt: an internal error, not bad input (CLI exit 1)."""


@dataclass(frozen=True)
class Revision:
    """One immutable snapshot, read back from its commit."""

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


def hub_root(path: str | os.PathLike[str] | None = None) -> Path:
    """The hub directory: explicit ``path`` (flag) > ``$GPAYN_HUB`` > ``$XDG_CACHE_HOME/gpayn/hub`` (``~/.cache``)."""
    if path is not None and str(path) != "":
        return Path(path).expanduser()
    if os.environ.get(ENV_HUB):
        return Path(os.environ[ENV_HUB]).expanduser()
    return Path(os.environ.get("XDG_CACHE_HOME") or Path("~/.cache").expanduser()) / "gpayn" / "hub"


def validate_repo_id(repo_id: str) -> str:
    """``namespace/name`` with ``[A-Za-z0-9._-]`` (starting alphanumeric, so no ``..`` or hidden dirs)."""
    if not isinstance(repo_id, str) or not _REPO_ID_RE.match(repo_id):
        raise HubError(f"invalid repo id {repo_id!r}: expected 'namespace/name' made of letters, digits, '.', '_' "
                       f"or '-', each part starting with a letter or digit")
    return repo_id


def validate_revision(revision: str) -> str:
    """A revision is a tag name: ``[A-Za-z0-9._-]``, starting alphanumeric, not a reserved word like ``latest``."""
    if not (isinstance(revision, str) and _REVISION_RE.match(revision) and ".." not in revision
            and not revision.endswith((".", ".lock")) and revision.lower() not in _RESERVED):
        raise HubError(f"invalid revision name {revision!r}: expected letters, digits, '.', '_' or '-' (starting with "
                       f"a letter or digit, not ending in '.' or '.lock'), and not one of {', '.join(sorted(_RESERVED))}")
    return revision


def _check_type(repo_type: str) -> str:
    if repo_type not in REPO_TYPES:
        raise HubError(f"unknown repo type {repo_type!r}; valid choices: {', '.join(REPO_TYPES)}")
    return repo_type


def resolve(spec: str) -> tuple[str, str]:
    """Split ``"ns/name@v2"`` into ``("ns/name", "v2")``; without ``@`` the revision is ``"latest"``."""
    repo_id, sep, revision = spec.partition("@")
    validate_repo_id(repo_id)
    if sep and revision != LATEST:
        validate_revision(revision)
    return repo_id, revision if sep else LATEST


def _git_dir(root: Path, repo_id: str, repo_type: str) -> Path:
    ns, name = validate_repo_id(repo_id).split("/")
    return root / f"{_check_type(repo_type)}s" / ns / name / "repo.git"


def _git(git_dir: Path, *args: str, stdin: bytes | None = None, work_tree: Path | None = None,
         index: Path | None = None) -> bytes:
    """Run git on one hub repository, isolated from the caller's repository, config and time zone."""
    exe = shutil.which("git")
    if exe is None:
        raise HubError("the local hub stores revisions with git, but no 'git' executable is on PATH; install git")
    user = os.environ.get("USER") or "gpayn"
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}
    env.update(GIT_CONFIG_NOSYSTEM="1", GIT_CONFIG_GLOBAL=os.devnull, GIT_TERMINAL_PROMPT="0", LC_ALL="C", TZ="UTC",
               GIT_AUTHOR_NAME=user, GIT_AUTHOR_EMAIL=f"{user}@gpayn-hub.invalid", GIT_COMMITTER_NAME=user,
               GIT_COMMITTER_EMAIL=f"{user}@gpayn-hub.invalid", **({"GIT_INDEX_FILE": str(index)} if index else {}))
    tree = [f"--work-tree={work_tree}"] if work_tree else []
    proc = subprocess.run([exe, f"--git-dir={git_dir}", *tree, *args], input=stdin, capture_output=True, env=env)
    if proc.returncode != 0:
        err = proc.stderr.decode(errors="replace").strip().splitlines()
        raise HubStorageError(f"git {args[0]} failed in {git_dir}: {err[-1] if err else proc.returncode}")
    return proc.stdout


def _tree(git_dir: Path, commit: str) -> dict[str, tuple[str, int]]:
    """Path -> (blob id, size) of every file of a commit."""
    entries = {}
    for record in filter(None, _git(git_dir, "ls-tree", "-r", "-l", "-z", "--full-tree", commit).split(b"\0")):
        meta, _, path = record.partition(b"\t")
        _, _, sha, size = meta.decode().split()
        entries[os.fsdecode(path)] = (sha, int(size) if size.isdigit() else -1)
    return entries


def _revisions(git_dir: Path) -> list[Revision]:
    """Every tagged push in push order: one walk of the linear history of ``main``, whose tags name revisions."""
    if not (git_dir / "HEAD").is_file():
        return []
    out = _git(git_dir, "log", "--first-parent", "--reverse", "--decorate-refs=refs/tags/", f"--format={_LOG_FORMAT}",
               "--branches=mai[n]").decode()  # a pattern: no error before the first push
    revisions = []
    for record in filter(None, (r.strip() for r in out.split("\x1e"))):
        commit, date, subject, user, files, size, source, refs = (f.strip() for f in record.split("\0"))
        if not files:  # pushed before the trailers existed
            entries = _tree(git_dir, commit)
            files, size = str(len(entries)), str(sum(s for _, s in entries.values()))
        for name in (r.removeprefix("tag: ") for r in refs.split(", ") if r.startswith("tag: ")):
            message = "" if subject == _default_message(name) else subject
            revisions.append(Revision(name, commit, date, message, int(files), int(size), source, user))
    return revisions


def _repo_info(root: Path, repo_id: str, repo_type: str) -> RepoInfo:
    git_dir = _git_dir(root, repo_id, repo_type)
    return RepoInfo(repo_id, repo_type, git_dir.parent, tuple(_revisions(git_dir)))


def _require_repo(root: Path, repo_id: str, repo_type: str) -> RepoInfo:
    info = _repo_info(root, repo_id, repo_type)
    if info.revisions:
        return info
    others = [t for t in REPO_TYPES if t != repo_type and _repo_info(root, repo_id, t).revisions]
    hint = f"; a {others[0]} repo of that name exists (use repo_type/--type {others[0]})" if others else ""
    known = ", ".join(r.repo_id for r in list_repos(root, repo_type)) or "(none)"
    raise HubError(f"no {repo_type} repo {repo_id!r} in hub {root}{hint}; known {repo_type} repos: {known}")


def _pick_revision(info: RepoInfo, revision: str) -> Revision:
    found = [r for r in info.revisions if r.name == revision] or ([info.revisions[-1]] if revision == LATEST else [])
    if not found:
        raise HubError(f"unknown revision {revision!r} of {info.repo_type} {info.repo_id!r}; known revisions: "
                       f"{', '.join(r.name for r in info.revisions)} (latest {info.revisions[-1].name})")
    return found[0]


def _default_message(name: str) -> str:
    return f"gpayn hub push {name}"


def _next_auto_name(existing: Sequence[str]) -> str:
    return f"v{max((int(m.group(1)) for n in existing if (m := _AUTO_RE.match(n))), default=0) + 1}"


def _excluded(name: str, rel: str, exclude: Sequence[str]) -> bool:
    return any(fnmatch.fnmatchcase(rel, p[1:]) if p.startswith("/") else fnmatch.fnmatchcase(name, p)
               for p in exclude)


def _scan(src: Path, exclude: Sequence[str]) -> list[tuple[str, Path]]:
    """(posix path, file) of everything to snapshot, following symlinks so that an HF-cache snapshot pushes bytes."""
    files: list[tuple[str, Path]] = []

    def walk(directory: Path, prefix: str, ancestors: frozenset[str]) -> None:
        for path in sorted(directory.iterdir()):
            rel = prefix + path.name
            if _excluded(path.name, rel, exclude):
                continue
            if path.is_dir():
                if os.path.realpath(path) in ancestors:
                    raise HubError(f"cannot push {src}: symlink {rel!r} loops back to {os.path.realpath(path)}")
                walk(path, rel + "/", ancestors | {os.path.realpath(path)})
            elif path.is_file() and "\n" not in rel:
                files.append((rel, path))
            else:
                raise HubError(f"cannot push {src}: {rel!r} is a broken symlink, not a regular file, or has a line "
                               f"break in its name")

    walk(src, "", frozenset({os.path.realpath(src)}))
    return files


@contextlib.contextmanager
def _locked(repo_dir: Path) -> Iterator[None]:
    """Serialise pushes to one repository (two pushes must not both become ``v3``)."""
    repo_dir.mkdir(parents=True, exist_ok=True)
    with open(repo_dir / ".lock", "a+") as fh:
        fcntl.flock(fh, fcntl.LOCK_EX)
        yield


def push(local_dir: str | os.PathLike[str], repo_id: str, *, repo_type: RepoType = "dataset",
         hub: str | os.PathLike[str] | None = None, message: str | None = None, revision: str | None = None,
         exclude: Sequence[str] = DEFAULT_EXCLUDE, remote: bool = False) -> str:
    """Snapshot ``local_dir`` as a new immutable revision of ``repo_id`` and return its name.

    The revision is ``revision`` if given (refused if it exists: revisions never change) or the next free ``vN``.
    Files matching ``exclude`` are left out; empty directories are not recorded.
    """
    validate_repo_id(repo_id)
    _check_type(repo_type)
    if revision is not None:
        validate_revision(revision)
    src = Path(local_dir).expanduser()
    if not src.is_dir():
        raise HubError(f"cannot push {src}: not a directory")
    if remote:
        return _push_remote(src, repo_id, repo_type, message, revision, exclude)
    files = _scan(src, exclude)  # before touching the hub: a refused push leaves nothing behind
    if not files:
        raise HubError(f"cannot push {src}: no files left after excluding {', '.join(exclude)}")
    git_dir = _git_dir(hub_root(hub), repo_id, repo_type)
    with _locked(git_dir.parent):
        if not (git_dir / "HEAD").is_file():
            _git(git_dir, "init", "--bare", "--quiet", "--initial-branch=main")
            (git_dir / "info").mkdir(exist_ok=True)
            (git_dir / "info" / "attributes").write_text(_NO_FILTERS)
            _git(git_dir, "config", "gc.auto", "0")  # datasets are mostly incompressible: no background repacks
        names = [r.name for r in _revisions(git_dir)]
        name = revision or _next_auto_name(names)
        if name in names:
            raise HubError(f"revision {name!r} of {repo_type} {repo_id!r} already exists and revisions are immutable; "
                           f"existing: {', '.join(names)}; push under a new name or omit the revision to get "
                           f"{_next_auto_name(names)}")
        paths = b"".join(os.fsencode(p.absolute()) + b"\n" for _, p in files)
        shas = _git(git_dir, "hash-object", "-w", "--no-filters", "--stdin-paths", stdin=paths).decode().split()
        listing = b"".join(f"{'100755' if os.access(p, os.X_OK) else '100644'} {sha}\t{rel}".encode() + b"\0"
                           for (rel, p), sha in zip(files, shas, strict=True))
        with tempfile.TemporaryDirectory(dir=git_dir.parent, prefix=".push-") as tmp:
            _git(git_dir, "update-index", "--add", "-z", "--index-info", stdin=listing, index=Path(tmp) / "index")
            tree = _git(git_dir, "write-tree", index=Path(tmp) / "index").decode().strip()
        head = _git(git_dir, "for-each-ref", "--format=%(objectname)", "refs/heads/main").decode().strip()
        trailers = f"Files: {len(files)}\nBytes: {sum(p.stat().st_size for _, p in files)}\nSource: {src.resolve()}"
        commit = _git(git_dir, "commit-tree", tree, *(["-p", head] if head else []), "-m",
                      message or _default_message(name), "-m", trailers).decode().strip()
        _git(git_dir, "update-ref", "refs/heads/main", commit)  # a kill before the tag leaves an untagged, unlisted commit
        _git(git_dir, "tag", name, commit)  # refuses an existing tag: the immutability backstop
    logger.info("pushed %s %s@%s: %d files", repo_type, repo_id, name, len(files))
    return name


def pull(repo_id: str, *, revision: str = LATEST, dest: str | os.PathLike[str], repo_type: RepoType = "dataset",
         hub: str | os.PathLike[str] | None = None, overwrite: bool = False, remote: bool = False) -> Path:
    """Materialise exactly the files of ``repo_id@revision`` into ``dest``, record the revision, return ``dest``.

    A non-empty ``dest`` is refused unless ``overwrite``. With ``overwrite``, the revision's files replace those at the
    same paths, and files that the previous pull recorded in ``dest`` brought but this revision lacks are removed
    when unmodified; anything else is kept. A failed pull leaves ``dest`` as it was.
    """
    validate_repo_id(repo_id)
    _check_type(repo_type)
    if revision != LATEST:
        validate_revision(revision)
    target, root = Path(dest).expanduser(), hub_root(hub)
    rev = None if remote else _pick_revision(_require_repo(root, repo_id, repo_type), revision)
    if target.exists() and not target.is_dir():
        raise HubError(f"cannot pull into {target}: it exists and is not a directory")
    existing = sorted(p.name for p in target.iterdir()) if target.is_dir() else []
    if existing and not overwrite:
        raise HubError(f"cannot pull into {target}: not empty ({len(existing)} entries, e.g. {existing[0]!r}); "
                       f"choose an empty/new directory or pass overwrite=True (--overwrite)")
    if rev is None:
        return _pull_remote(repo_id, repo_type, revision, target)
    git_dir = _git_dir(root, repo_id, repo_type)
    previous = _read_record(target) if existing else {}
    target.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=target.parent, prefix=f".{target.name}.pull-") as tmp:
        staged = Path(tmp) / "tree"
        staged.mkdir()  # with the umask's permissions: it becomes ``dest``
        _git(git_dir, "checkout", rev.commit, "--", ".", work_tree=staged, index=Path(tmp) / "index")
        record = {"repo_id": repo_id, "repo_type": repo_type, "revision": rev.name, "commit": rev.commit,
                  "hub": str(root)}
        (staged / REVISION_FILE).write_text(json.dumps(record, indent=2) + "\n")
        if existing:
            _move_over(staged, target)
        elif target.is_dir():  # empty: perhaps a mount point or a symlink, so fill it rather than replace it
            for child in staged.iterdir():
                child.rename(target / child.name)
        else:
            staged.rename(target)
    if (previous.get("repo_id"), previous.get("repo_type")) == (repo_id, repo_type) and previous.get("commit"):
        _remove_stale(git_dir, previous["commit"], rev.commit, target)
    logger.info("pulled %s %s@%s into %s", repo_type, repo_id, rev.name, target)
    return target


def _read_record(root: Path) -> dict[str, str]:
    with contextlib.suppress(OSError, ValueError):
        data = json.loads((root / REVISION_FILE).read_text())
        return data if isinstance(data, dict) else {}
    return {}


def _move_over(staged: Path, target: Path) -> None:
    files = [p for p in sorted(staged.rglob("*")) if p.is_file()]
    for path in files:  # refuse before moving anything if a user directory sits where a file must go
        if (target / path.relative_to(staged)).is_dir():
            raise HubError(f"cannot pull into {target}: {path.relative_to(staged).as_posix()!r} is a directory there "
                           f"but a file in the revision")
    for path in files:
        (target / path.relative_to(staged)).parent.mkdir(parents=True, exist_ok=True)
        path.replace(target / path.relative_to(staged))


def _remove_stale(git_dir: Path, old: str, new: str, target: Path) -> None:
    """Remove the files ``old`` brought that ``new`` lacks, if unmodified (the hub keeps them); log the rest."""
    before, after = _tree(git_dir, old), _tree(git_dir, new)
    stale = [rel for rel in before if rel not in after and (target / rel).is_file()]
    paths = b"".join(os.fsencode((target / rel).absolute()) + b"\n" for rel in stale)
    shas = _git(git_dir, "hash-object", "--no-filters", "--stdin-paths", stdin=paths).decode().split() if stale else []
    kept = [rel for rel, sha in zip(stale, shas, strict=True) if sha != before[rel][0]]
    for rel in set(stale) - set(kept):
        (target / rel).unlink()
    if kept:
        logger.warning("kept %d modified file(s) in %s that this revision lacks, e.g. %r", len(kept), target, kept[0])


def list_repos(hub: str | os.PathLike[str] | None = None, repo_type: RepoType | None = None) -> list[RepoInfo]:
    """Every repository with at least one revision, sorted by type then id."""
    root = hub_root(hub)
    repos = []
    for kind in REPO_TYPES if repo_type is None else (_check_type(repo_type),):
        for git_dir in sorted((root / f"{kind}s").glob("*/*/repo.git")):
            repo_id = f"{git_dir.parent.parent.name}/{git_dir.parent.name}"
            if _REPO_ID_RE.match(repo_id) and (info := _repo_info(root, repo_id, kind)).revisions:
                repos.append(info)
    return repos


def list_revisions(repo_id: str, *, repo_type: RepoType = "dataset",
                   hub: str | os.PathLike[str] | None = None) -> list[Revision]:
    """The revisions of one repository in push order (the last one is ``latest``)."""
    return list(_require_repo(hub_root(hub), repo_id, repo_type).revisions)


def _endpoint() -> str:
    for var in ENV_ENDPOINTS:
        if os.environ.get(var):
            return os.environ[var]
    raise HubError(f"remote mode needs a Hugging Face endpoint in ${' or $'.join(ENV_ENDPOINTS)}; none is set")


def _push_remote(src: Path, repo_id: str, repo_type: str, message: str | None, revision: str | None,
                 exclude: Sequence[str]) -> str:
    from huggingface_hub import HfApi

    api = HfApi(endpoint=_endpoint())
    api.create_repo(repo_id, repo_type=repo_type, exist_ok=True)
    tags = sorted(t.name for t in api.list_repo_refs(repo_id, repo_type=repo_type).tags)
    name = revision or _next_auto_name(tags)
    if name in tags:
        raise HubError(f"revision {name!r} of {repo_type} {repo_id!r} already exists at {_endpoint()}; existing: "
                       f"{', '.join(tags)}")
    ignore = [q for p in exclude for q in ([p[1:], f"{p[1:]}/*"] if p.startswith("/")
                                           else [p, f"*/{p}", f"{p}/*", f"*/{p}/*"])]
    # delete_patterns="*" makes the remote commit mirror the folder (a snapshot), like a local push.
    commit = api.upload_folder(folder_path=src, repo_id=repo_id, repo_type=repo_type, delete_patterns="*",
                               commit_message=message or _default_message(name), ignore_patterns=ignore)
    api.create_tag(repo_id, tag=name, revision=commit.oid, tag_message=message or _default_message(name),
                   repo_type=repo_type)
    return name


def _pull_remote(repo_id: str, repo_type: str, revision: str, target: Path) -> Path:
    from huggingface_hub import snapshot_download

    return Path(snapshot_download(repo_id, repo_type=repo_type, revision=None if revision == LATEST else revision,
                                  local_dir=target, endpoint=_endpoint()))


class _ArgumentParser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit code 2, like every other refusal of this CLI."""

    def error(self, message: str) -> Any:
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def _human(n: int) -> str:
    for unit in ("B", "KiB", "MiB"):
        if n < 1024:
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024  # type: ignore[assignment]
    return f"{n:.1f} GiB"


def _table(rows: list[list[str]]) -> str:
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() + "\n" for r in rows)


def _as_json(infos: Sequence[RepoInfo]) -> str:
    return json.dumps([{"repo_id": i.repo_id, "repo_type": i.repo_type, "path": str(i.path),
                        "revisions": [dataclasses.asdict(r) for r in i.revisions]} for i in infos], indent=2) + "\n"


def _cmd_push(args: argparse.Namespace) -> str:
    repo_id, at = resolve(args.repo_id) if "@" in args.repo_id else (validate_repo_id(args.repo_id), None)
    if at is not None and args.revision is not None and at != args.revision:
        raise HubError(f"two revisions given: {args.repo_id!r} and --revision {args.revision!r}")
    if at == LATEST:
        raise HubError("'latest' is not a revision name one can push; omit it to get the next vN")
    name = push(args.local_dir, repo_id, repo_type=args.type, hub=args.hub, message=args.message,
                revision=args.revision or at, exclude=(*DEFAULT_EXCLUDE, *args.exclude), remote=args.remote)
    if args.remote:
        return f"pushed {args.type} {repo_id}@{name} to {_endpoint()}\n"
    rev = _pick_revision(_require_repo(hub_root(args.hub), repo_id, args.type), name)
    return f"pushed {args.type} {repo_id}@{name} ({rev.files} files, {_human(rev.total_bytes)}) to {hub_root(args.hub)}\n"


def _cmd_pull(args: argparse.Namespace) -> str:
    repo_id, revision = resolve(args.repo_id)
    dest = pull(repo_id, revision=revision, dest=args.dest, repo_type=args.type, hub=args.hub,
                overwrite=args.overwrite, remote=args.remote)
    if args.remote:
        return f"pulled {args.type} {repo_id}@{revision} into {dest}\n"
    rev = _pick_revision(_require_repo(hub_root(args.hub), repo_id, args.type), _read_record(dest)["revision"])
    return f"pulled {args.type} {repo_id}@{rev.name} ({rev.files} files, {_human(rev.total_bytes)}) into {dest}\n"


def _cmd_list(args: argparse.Namespace) -> str:
    root = hub_root(args.hub)
    if args.repo_id is None:
        repos = list_repos(root, args.type)
        if args.json or not repos:
            return _as_json(repos) if args.json else f"no repos in hub {root}\n"
        return _table([["TYPE", "REPO", "REVISIONS", "LATEST", "SIZE", "UPDATED"]] + [
            [r.repo_type, r.repo_id, " ".join(v.name for v in r.revisions[-6:]), r.revisions[-1].name,
             _human(r.revisions[-1].total_bytes), r.revisions[-1].timestamp] for r in repos])
    repo_id = validate_repo_id(args.repo_id)
    types = [args.type] if args.type else [t for t in REPO_TYPES if _repo_info(root, repo_id, t).revisions]
    infos = [_require_repo(root, repo_id, t) for t in types or ["dataset"]]
    if args.json:
        return _as_json(infos)
    return "".join(f"{i.repo_type} {i.repo_id} ({len(i.revisions)} revisions) in {i.path}\n" + _table(
        [["REVISION", "PUSHED", "FILES", "SIZE", "COMMIT", "MESSAGE"]] + [
            [r.name + (" (latest)" if r is i.latest else ""), r.timestamp, str(r.files), _human(r.total_bytes),
             r.commit[:12], r.message] for r in i.revisions]) for i in infos)


def _parser() -> argparse.ArgumentParser:
    ap = _ArgumentParser(prog="python -m gpayn_data.hub", description=__doc__.splitlines()[0])
    common = _ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=0, help="log progress (-vv: debug, tracebacks)")
    common.add_argument("--hub", default=None, help=f"hub directory (default ${ENV_HUB} or ~/.cache/gpayn/hub)")
    sub = ap.add_subparsers(dest="command", required=True, help="what to do")
    p = sub.add_parser("push", parents=[common], help="snapshot a folder as a new immutable revision")
    p.add_argument("local_dir", type=Path, help="folder to snapshot (a dataset root or a checkpoint folder)")
    p.add_argument("repo_id", help="namespace/name (namespace/name@REV is the same as --revision REV)")
    p.add_argument("--revision", default=None, help="tag name for the new revision (default: next vN)")
    p.add_argument("--message", "-m", default=None, help="note stored with the revision")
    p.add_argument("--exclude", action="append", default=[], metavar="PATTERN",
                   help=f"also leave out matching names ('/x' anchors at the root); always excluded: "
                        f"{' '.join(DEFAULT_EXCLUDE)}")
    p.set_defaults(func=_cmd_push)
    q = sub.add_parser("pull", parents=[common], help="materialise one revision into a directory")
    q.add_argument("repo_id", metavar="REPO_ID[@REV]", help="namespace/name, optionally @revision (default latest)")
    q.add_argument("--dest", type=Path, required=True, help="directory to write the revision into")
    q.add_argument("--overwrite", action="store_true", help="allow a non-empty --dest")
    q.set_defaults(func=_cmd_pull)
    for s in (p, q):
        s.add_argument("--type", choices=REPO_TYPES, default="dataset", help="dataset (default) or model")
        s.add_argument("--remote", action="store_true", help="use $GPAYN_HUB_ENDPOINT/$HF_ENDPOINT instead")
    ls = sub.add_parser("list", parents=[common], help="list repos, or the revisions of one repo")
    ls.add_argument("repo_id", nargs="?", default=None, help="list this repo's revisions (default: list the repos)")
    ls.add_argument("--type", choices=REPO_TYPES, default=None, help="only datasets or only models")
    ls.add_argument("--json", action="store_true", help="machine-readable output")
    ls.set_defaults(func=_cmd_list)
    return ap


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit code (0 ok, 2 bad input/refused, 1 internal error, 130 interrupted)."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:  # argparse already printed its one-line usage error (or --help)
        return int(exc.code) if isinstance(exc.code, int) else 2
    logging.basicConfig(level=(logging.WARNING, logging.INFO, logging.DEBUG)[min(args.verbose, 2)],
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        sys.stdout.write(args.func(args))
        return 0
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
