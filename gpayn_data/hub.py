"""A local, versioned, offline hub for datasets and checkpoints: ``python -m gpayn_data.hub push|pull|list``.

One bare git repository per dataset or checkpoint, ``<hub>/{datasets,models}/<ns>/<name>/repo.git``, under
``--hub`` / ``$GPAYN_HUB`` / ``$XDG_CACHE_HOME/gpayn/hub`` (default ``~/.cache/gpayn/hub``). A push is ``git add`` +
``git commit`` + ``git tag`` of a staged copy of the folder (hard links; symlinks followed, so an HF-cache snapshot
pushes bytes; scratch like ``images/`` left out); the tag is the revision (the next ``vN`` or a new name) and tags
never move, so revisions are immutable. The repository is the only index: a listing is one ``git log`` whose commits
carry ``Files``/``Bytes``/``Source`` trailers. Git runs with an isolated config and an ``info/attributes`` unsetting
every filter, so neither a folder's ``.gitattributes``/``.gitignore`` nor the user's config change the bytes. A pull
checks a revision out beside ``dest``, moves it in and writes ``.gpayn_hub_revision`` there (``gpayn_data.inspect``
shows it). ``--remote`` goes through ``huggingface_hub`` to ``$GPAYN_HUB_ENDPOINT`` / ``$HF_ENDPOINT`` instead (untested
offline). Exit codes: 0 ok, 2 bad input or refused (one line), 1 internal or a full disk (one line).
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
from pathlib import Path
from typing import Literal, NoReturn

from envs.errors import GpaynError, disk_full_line
from gpayn_data import faults

logger = logging.getLogger("gpayn_data.hub")  # stable name even when run as __main__

RepoType = Literal["dataset", "model"]
REPO_TYPES: tuple[str, ...] = ("dataset", "model")
LATEST = "latest"
ENV_HUB = "GPAYN_HUB"
ENV_ENDPOINTS: tuple[str, ...] = ("GPAYN_HUB_ENDPOINT", "HF_ENDPOINT")
REVISION_FILE = ".gpayn_hub_revision"
"""Written at the root of every pull (JSON: repo_id, repo_type, revision, commit, hub); never pushed."""
DEFAULT_EXCLUDE: tuple[str, ...] = ("/images", ".cache", "__pycache__", ".git", ".DS_Store", "/" + REVISION_FILE)
"""Never pushed: LeRobot's pre-encoding frame dump (root ``images/``, which LeRobot's own push skips too), caches,
bytecode, nested git metadata and a pull's record. "/x" matches from the folder root, any other pattern a name."""

_PART = r"[A-Za-z0-9][A-Za-z0-9._-]{0,95}"
_REPO_ID_RE = re.compile(rf"^{_PART}/{_PART}$")
_REVISION_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,99}$")
_RESERVED = frozenset({"latest", "head", "main"})
_NO_FILTERS = "* -text -filter -ident -export-ignore -export-subst -working-tree-encoding\n"
_LOG = "%H%x00%cI%x00%s%x00%(trailers:key=Files,valueonly)%x00%(trailers:key=Bytes,valueonly)" \
       "%x00%(trailers:key=Source,valueonly)%x00%D%x1e"


class HubError(GpaynError):
    """A hub request was refused or named something that does not exist; the message says what does."""


class HubStorageError(HubError):
    """Git failed or the hub is corrupt: an internal error, not bad input (CLI exit 1)."""


@dataclasses.dataclass(frozen=True)
class Revision:
    """One immutable snapshot, read back from its commit."""

    name: str
    commit: str
    timestamp: str  # ISO-8601, UTC
    message: str
    files: int
    total_bytes: int
    source: str = ""


@dataclasses.dataclass(frozen=True)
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
        raise HubError(f"invalid revision name {revision!r}: expected letters, digits, '.', '_' or '-' (starting "
                       f"with a letter or digit, not ending in '.' or '.lock'), and not {', '.join(sorted(_RESERVED))}")
    return revision


def _check_type(repo_type: str) -> None:
    if repo_type not in REPO_TYPES:
        raise HubError(f"unknown repo type {repo_type!r}; valid choices: {', '.join(REPO_TYPES)}")


def _check(repo_id: str, repo_type: str, revision: str | None = None) -> None:
    validate_repo_id(repo_id)
    _check_type(repo_type)
    if revision not in (None, LATEST):
        validate_revision(revision)


def resolve(spec: str) -> tuple[str, str]:
    """Split ``"ns/name@v2"`` into ``("ns/name", "v2")``; without ``@`` the revision is ``"latest"``."""
    repo_id, sep, revision = spec.partition("@")
    validate_repo_id(repo_id)
    if sep and revision != LATEST:
        validate_revision(revision)
    return repo_id, revision if sep else LATEST


def _git_dir(root: Path, repo_id: str, repo_type: str) -> Path:
    return root / f"{repo_type}s" / repo_id / "repo.git"


def _git(git_dir: Path, *args: str, work_tree: Path | None = None, index: Path | None = None,
         stdin: bytes | None = None) -> str:
    """Run git on one hub repository, isolated from the caller's repository, config and time zone."""
    if shutil.which("git") is None:
        raise HubError("the local hub stores revisions with git, but no 'git' executable is on PATH; install git")
    user = os.environ.get("USER") or "gpayn"
    env = {k: v for k, v in os.environ.items() if not k.startswith("GIT_")}
    env.update(GIT_CONFIG_NOSYSTEM="1", GIT_CONFIG_GLOBAL=os.devnull, GIT_TERMINAL_PROMPT="0", LC_ALL="C", TZ="UTC",
               GIT_AUTHOR_NAME=user, GIT_AUTHOR_EMAIL=f"{user}@gpayn-hub.invalid", GIT_COMMITTER_NAME=user,
               GIT_COMMITTER_EMAIL=f"{user}@gpayn-hub.invalid")
    if index:
        env["GIT_INDEX_FILE"] = str(index.absolute())  # git resolves a relative one inside the work tree
    tree = [f"--work-tree={work_tree.absolute()}"] if work_tree else []
    proc = subprocess.run(["git", f"--git-dir={git_dir}", *tree, *args], capture_output=True, env=env, input=stdin)
    if proc.returncode != 0:
        err = proc.stderr.decode(errors="replace").strip().splitlines()
        raise HubStorageError(f"git {args[0]} failed in {git_dir}: {err[-1] if err else proc.returncode}")
    return proc.stdout.decode(errors="surrogateescape")


def _revisions(git_dir: Path) -> list[Revision]:
    """Every tagged push in push order: one walk of the linear history of ``main``, whose tags name revisions."""
    if not (git_dir / "HEAD").is_file():
        return []
    out = _git(git_dir, "log", "--first-parent", "--reverse", "--decorate-refs=refs/tags/", f"--format={_LOG}",
               "--branches=mai[n]")  # a pattern: no error before the first push
    revisions = []
    for record in filter(None, (r.strip() for r in out.split("\x1e"))):
        commit, date, subject, files, size, source, refs = (f.strip() for f in record.split("\0"))
        for name in (r.removeprefix("tag: ") for r in refs.split(", ") if r.startswith("tag: ")):
            message = "" if subject == _default_message(name) else subject
            revisions.append(Revision(name, commit, date, message, int(files), int(size), source))
    return revisions


def _repo(root: Path, repo_id: str, repo_type: str, *, required: bool = True) -> RepoInfo:
    git_dir = _git_dir(root, repo_id, repo_type)
    info = RepoInfo(repo_id, repo_type, git_dir.parent, tuple(_revisions(git_dir)))
    if info.revisions or not required:
        return info
    others = [t for t in REPO_TYPES if t != repo_type and _revisions(_git_dir(root, repo_id, t))]
    hint = f"; a {others[0]} repo of that name exists (use repo_type/--type {others[0]})" if others else ""
    known = ", ".join(r.repo_id for r in list_repos(root, repo_type)) or "(none)"
    raise HubError(f"no {repo_type} repo {repo_id!r} in hub {root}{hint}; known {repo_type} repos: {known}")


def _pick(info: RepoInfo, revision: str) -> Revision:
    found = [r for r in info.revisions if r.name == revision] or ([info.revisions[-1]] if revision == LATEST else [])
    if not found:
        raise HubError(f"unknown revision {revision!r} of {info.repo_type} {info.repo_id!r}; known revisions: "
                       f"{', '.join(r.name for r in info.revisions)} (latest {info.revisions[-1].name})")
    return found[0]


def _default_message(name: str) -> str:
    return f"gpayn hub push {name}"


def _next_name(existing: Sequence[str]) -> str:
    return f"v{max((int(n[1:]) for n in existing if re.fullmatch(r'v[0-9]+', n)), default=0) + 1}"


def _scan(src: Path, exclude: Sequence[str]) -> list[tuple[str, Path]]:
    """(posix path, file) of everything to snapshot, following symlinks (refusing loops and special files)."""
    files: list[tuple[str, Path]] = []

    def walk(directory: Path, prefix: str, ancestors: frozenset[str]) -> None:
        for path in sorted(directory.iterdir()):
            rel = prefix + path.name
            if any(fnmatch.fnmatchcase(rel, p[1:]) if p[0] == "/" else fnmatch.fnmatchcase(path.name, p)
                   for p in exclude):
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


def _stage(files: list[tuple[str, Path]], stage: Path) -> None:
    """Hard links of the files' targets under ``stage`` (a copy across file systems): git adds them as bytes."""
    for rel, path in files:
        (stage / rel).parent.mkdir(parents=True, exist_ok=True)
        try:
            os.link(os.path.realpath(path), stage / rel)
        except OSError:
            shutil.copy2(path, stage / rel)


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
    """Snapshot ``local_dir`` as a new immutable revision of ``repo_id`` and return its name: ``revision`` if given
    (refused if it exists) or the next free ``vN``. ``exclude`` patterns are left out; empty directories too."""
    _check(repo_id, repo_type)
    if revision is not None:
        validate_revision(revision)
    src = Path(local_dir).expanduser()
    if not src.is_dir():
        raise HubError(f"cannot push {src}: not a directory")
    from gpayn_data.integrity import is_dataset, require_intact

    if repo_type == "dataset" and is_dataset(src):
        require_intact(src)  # a damaged dataset never becomes a revision
    if remote:
        return _push_remote(src, repo_id, repo_type, message, revision, exclude)
    files = _scan(src, exclude)  # before touching the hub: a refused push leaves nothing behind
    if not files:
        raise HubError(f"cannot push {src}: no files left after excluding {', '.join(exclude)}")
    git_dir = _git_dir(hub_root(hub), repo_id, repo_type)
    with _locked(git_dir.parent), tempfile.TemporaryDirectory(dir=git_dir.parent, prefix=".push-") as tmp:
        if not (git_dir / "HEAD").is_file():
            _git(git_dir, "init", "--bare", "--quiet", "--initial-branch=main")
            (git_dir / "info").mkdir(exist_ok=True)
            (git_dir / "info" / "attributes").write_text(_NO_FILTERS)
            _git(git_dir, "config", "gc.auto", "0")  # datasets are mostly incompressible: no background repacks
        names = [r.name for r in _revisions(git_dir)]
        name = revision or _next_name(names)
        if name in names:
            raise HubError(f"revision {name!r} of {repo_type} {repo_id!r} already exists and revisions are immutable; "
                           f"existing: {', '.join(names)}; push under a new name or omit the revision to get "
                           f"{_next_name(names)}")
        stage, index = Path(tmp) / "tree", Path(tmp) / "index"
        # a full disk (or a kill) before the tag leaves at most unlisted objects: every revision stays as it was
        with faults.write_site("push", git_dir):
            _stage(files, stage)
            _git(git_dir, "add", "--all", "--force", ".", work_tree=stage, index=index)  # --force: no .gitignore
            trailers = (f"Files: {len(files)}\nBytes: {sum(p.stat().st_size for _, p in files)}\n"
                        f"Source: {src.resolve()}")
            _git(git_dir, "commit", "--quiet", "--no-verify", "--allow-empty", "-m",
                 message or _default_message(name), "-m", trailers, work_tree=stage, index=index)  # killed before
            _git(git_dir, "tag", name, "main")  # the tag: an unlisted commit; refuses an existing tag: immutability
    logger.info("pushed %s %s@%s: %d files", repo_type, repo_id, name, len(files))
    return name


def pull(repo_id: str, *, revision: str = LATEST, dest: str | os.PathLike[str], repo_type: RepoType = "dataset",
         hub: str | os.PathLike[str] | None = None, overwrite: bool = False, remote: bool = False) -> Path:
    """Materialise exactly the files of ``repo_id@revision`` into ``dest``, record the revision, return ``dest``.

    A non-empty ``dest`` is refused unless ``overwrite``: then the revision's files replace those at the same paths
    and files the previous pull brought that this revision lacks are removed if unmodified; anything else is kept.
    A failed pull leaves ``dest`` as it was."""
    _check(repo_id, repo_type, revision)
    target, root = Path(dest).expanduser(), hub_root(hub)
    rev = None if remote else _pick(_repo(root, repo_id, repo_type), revision)
    if target.exists() and not target.is_dir():
        raise HubError(f"cannot pull into {target}: it exists and is not a directory")
    existing = sorted(p.name for p in target.iterdir()) if target.is_dir() else []
    if existing and not overwrite:
        raise HubError(f"cannot pull into {target}: not empty ({len(existing)} entries, e.g. {existing[0]!r}); "
                       f"choose an empty/new directory or pass overwrite=True (--overwrite)")
    if rev is None:
        from huggingface_hub import snapshot_download

        return Path(snapshot_download(repo_id, repo_type=repo_type, revision=None if revision == LATEST else revision,
                                      local_dir=target, endpoint=_endpoint()))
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
        if target.is_dir():  # fill it (a mount point, a symlink, or --overwrite), moving file by file
            shutil.copytree(staged, target, dirs_exist_ok=True, copy_function=os.replace)
        else:
            staged.rename(target)
    if (previous.get("repo_id"), previous.get("repo_type")) == (repo_id, repo_type) and previous.get("commit"):
        _remove_stale(git_dir, previous["commit"], rev.commit, target)
    logger.info("pulled %s %s@%s into %s", repo_type, repo_id, rev.name, target)
    return target


def _read_record(root: Path) -> dict[str, str]:
    with contextlib.suppress(OSError, ValueError, AttributeError):
        return dict(json.loads((root / REVISION_FILE).read_text()))
    return {}


def _remove_stale(git_dir: Path, old: str, new: str, target: Path) -> None:
    """Remove the files ``old`` brought that ``new`` lacks, if unmodified (the hub keeps them); log the rest."""
    def blobs(commit: str) -> dict[str, str]:
        rows = _git(git_dir, "ls-tree", "-r", "-z", "--full-tree", commit).split("\0")
        return {path: meta.split()[2] for meta, _, path in (r.partition("\t") for r in rows if r)}

    before, after = blobs(old), blobs(new)
    for rel in (r for r in before if r not in after and (target / r).is_file()):
        path = target / rel
        if _git(git_dir, "hash-object", "--no-filters", str(path.absolute())).strip() == before[rel]:
            path.unlink()
        else:
            logger.warning("kept %s: modified, and not part of this revision", path)


def list_repos(hub: str | os.PathLike[str] | None = None, repo_type: RepoType | None = None) -> list[RepoInfo]:
    """Every repository with at least one revision, sorted by type then id."""
    root = hub_root(hub)
    kinds = REPO_TYPES if repo_type is None else (repo_type,)
    for kind in kinds:
        _check_type(kind)
    found = ((kind, f"{g.parent.parent.name}/{g.parent.name}") for kind in kinds
             for g in sorted((root / f"{kind}s").glob("*/*/repo.git")))
    infos = (_repo(root, rid, kind, required=False) for kind, rid in found if _REPO_ID_RE.match(rid))
    return [i for i in infos if i.revisions]


def list_revisions(repo_id: str, *, repo_type: RepoType = "dataset",
                   hub: str | os.PathLike[str] | None = None) -> list[Revision]:
    """The revisions of one repository in push order (the last one is ``latest``)."""
    _check(repo_id, repo_type)
    return list(_repo(hub_root(hub), repo_id, repo_type).revisions)


def _endpoint() -> str:
    endpoint = next((os.environ[v] for v in ENV_ENDPOINTS if os.environ.get(v)), None)
    if endpoint is None:
        raise HubError(f"remote mode needs a Hugging Face endpoint in ${' or $'.join(ENV_ENDPOINTS)}; none is set")
    return endpoint


def _push_remote(src: Path, repo_id: str, repo_type: str, message: str | None, revision: str | None,
                 exclude: Sequence[str]) -> str:
    from huggingface_hub import HfApi

    api = HfApi(endpoint=_endpoint())
    api.create_repo(repo_id, repo_type=repo_type, exist_ok=True)
    tags = sorted(t.name for t in api.list_repo_refs(repo_id, repo_type=repo_type).tags)
    name = revision or _next_name(tags)
    if name in tags:
        raise HubError(f"revision {name!r} of {repo_type} {repo_id!r} already exists at {_endpoint()}; existing: "
                       f"{', '.join(tags)}")
    ignore = [q for p in exclude
              for q in ([p[1:], f"{p[1:]}/*"] if p[0] == "/" else [p, f"*/{p}", f"{p}/*", f"*/{p}/*"])]
    text = message or _default_message(name)
    commit = api.upload_folder(folder_path=src, repo_id=repo_id, repo_type=repo_type, commit_message=text,
                               ignore_patterns=ignore, delete_patterns="*")  # "*": the commit mirrors the folder
    api.create_tag(repo_id, tag=name, revision=commit.oid, tag_message=text, repo_type=repo_type)
    return name


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line on stderr and exit code 2, like every other refusal of this CLI."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {self.prog}: {message} (see --help)\n")


def _describe(verb: str, args: argparse.Namespace, repo_id: str, name: str, where: str) -> str:
    if args.remote:
        return f"{verb} {args.type} {repo_id}@{name} ({_endpoint()})\n"
    rev = _pick(_repo(hub_root(args.hub), repo_id, args.type), name)
    return f"{verb} {args.type} {repo_id}@{rev.name} ({rev.files} files, {rev.total_bytes / 2**20:.1f} MiB) {where}\n"


def _cmd_push(args: argparse.Namespace) -> str:
    repo_id, at = resolve(args.repo_id) if "@" in args.repo_id else (validate_repo_id(args.repo_id), None)
    if at == LATEST or (at and args.revision and at != args.revision):
        raise HubError(f"cannot push {args.repo_id!r} with --revision {args.revision!r}: give one new revision name "
                       "(not 'latest'), or none to get the next vN")
    name = push(args.local_dir, repo_id, repo_type=args.type, hub=args.hub, message=args.message,
                revision=args.revision or at, exclude=(*DEFAULT_EXCLUDE, *args.exclude), remote=args.remote)
    return _describe("pushed", args, repo_id, name, f"to {hub_root(args.hub)}")


def _cmd_pull(args: argparse.Namespace) -> str:
    repo_id, revision = resolve(args.repo_id)
    dest = pull(repo_id, revision=revision, dest=args.dest, repo_type=args.type, hub=args.hub,
                overwrite=args.overwrite, remote=args.remote)
    return _describe("pulled", args, repo_id, _read_record(dest).get("revision", revision), f"into {dest}")


def _cmd_list(args: argparse.Namespace) -> str:
    root = hub_root(args.hub)
    if args.repo_id is None:
        infos = list_repos(root, args.type)
    else:
        types = [args.type] if args.type else [t for t in REPO_TYPES if _revisions(_git_dir(root, args.repo_id, t))]
        infos = [_repo(root, validate_repo_id(args.repo_id), t) for t in types or ["dataset"]]
    if args.json:
        return json.dumps([{**dataclasses.asdict(i), "path": str(i.path)} for i in infos], indent=2) + "\n"
    rows = [["TYPE", "REPO", "REVISION", "PUSHED", "FILES", "SIZE", "COMMIT", "MESSAGE"]]
    rows += [[i.repo_type, i.repo_id, r.name + (" (latest)" if r is i.latest else ""), r.timestamp, str(r.files),
              f"{r.total_bytes / 2**20:.1f} MiB", r.commit[:12], r.message] for i in infos for r in i.revisions]
    widths = [max(map(len, col)) for col in zip(*rows, strict=True)]
    table = "".join("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() + "\n" for r in rows)
    return table if len(rows) > 1 else f"no repos in hub {root}\n"


def _parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m gpayn_data.hub", description=__doc__.splitlines()[0])
    common = _Parser(add_help=False)
    common.add_argument("-v", "--verbose", action="count", default=0, help="log progress (-vv: debug, tracebacks)")
    common.add_argument("--hub", default=None, help=f"hub directory (default ${ENV_HUB} or ~/.cache/gpayn/hub)")
    sub = ap.add_subparsers(dest="command", required=True, help="what to do")
    push_p = sub.add_parser("push", parents=[common], help="snapshot a folder as a new immutable revision")
    push_p.add_argument("local_dir", type=Path, help="folder to snapshot (a dataset root or a checkpoint folder)")
    push_p.add_argument("repo_id", help="namespace/name (namespace/name@REV is the same as --revision REV)")
    push_p.add_argument("--revision", default=None, help="tag name for the new revision (default: next vN)")
    push_p.add_argument("--message", "-m", default=None, help="note stored with the revision")
    push_p.add_argument("--exclude", action="append", default=[], metavar="PATTERN",
                        help=f"also leave out matching names ('/x' anchors at the root); always: {DEFAULT_EXCLUDE}")
    pull_p = sub.add_parser("pull", parents=[common], help="materialise one revision into a directory")
    pull_p.add_argument("repo_id", metavar="REPO_ID[@REV]", help="namespace/name[@revision] (default latest)")
    pull_p.add_argument("--dest", type=Path, required=True, help="directory to write the revision into")
    pull_p.add_argument("--overwrite", action="store_true", help="allow a non-empty --dest")
    list_p = sub.add_parser("list", parents=[common], help="list repos, or the revisions of one repo")
    list_p.add_argument("repo_id", nargs="?", help="list this repo's revisions (default: list the repos)")
    list_p.add_argument("--type", choices=REPO_TYPES, default=None, help="only datasets or only models")
    list_p.add_argument("--json", action="store_true", help="machine-readable output")
    for p, func in ((push_p, _cmd_push), (pull_p, _cmd_pull), (list_p, _cmd_list)):
        p.set_defaults(func=func)
        if p is not list_p:
            p.add_argument("--type", choices=REPO_TYPES, default="dataset", help="dataset (default) or model")
            p.add_argument("--remote", action="store_true", help="use $GPAYN_HUB_ENDPOINT/$HF_ENDPOINT instead")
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
    except KeyboardInterrupt:
        sys.stderr.write("interrupted\n")
        return 130
    except Exception as exc:  # noqa: BLE001 - every failure becomes one line; -vv logs the traceback
        logger.debug("failed", exc_info=True)
        full = disk_full_line(exc, "rerun the same command to resume")
        if full is not None:  # exit 1, as every CLI (``envs.errors.cli_main``)
            sys.stderr.write(full + "\n")
            return 1
        bad_input = isinstance(exc, GpaynError) and not isinstance(exc, HubStorageError)
        sys.stderr.write(f"error: {exc}\n" if bad_input else f"internal error: {type(exc).__name__}: {exc}\n")
        return 2 if bad_input else 1


if __name__ == "__main__":
    sys.exit(main())
