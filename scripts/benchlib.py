"""What the benchmark scripts share: a git worktree of an earlier commit to time beside the current code."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def worktree(rev: str, who: str) -> Path:
    """A detached checkout of commit REV in a temporary folder (SystemExit, naming the script ``who``, when
    REV is not a commit)."""
    path = Path(tempfile.mkdtemp(prefix=f"deg-{who}-")) / "checkout"
    res = subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", "-f", str(path), rev],
                         capture_output=True, text=True)
    if res.returncode:
        path.parent.rmdir()
        raise SystemExit(f"{who}: --baseline {rev}: {res.stderr.strip().splitlines()[-1]}")
    return path


def remove_worktree(path: Path) -> None:
    """Remove a checkout made by :func:`worktree`, and its temporary folder."""
    subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(path)],
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    shutil.rmtree(path.parent, ignore_errors=True)
