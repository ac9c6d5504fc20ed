"""The small file modules of app/io/ against bytes, hashes and text worked out by hand: an atomic write's exact
bytes and mode, no temporary file left beside it, an old file kept whole when a write fails part way, every
refusal of a folder, a FIFO or a missing folder word for word, content digests recomputed with hashlib, and
aligned tables, t intervals and lazy exports (written to kill mutants of app/io/; docs/benchmarks.md,
"Mutation testing")."""

from __future__ import annotations

import hashlib
import math
import os
import stat

import pytest

from app.errors import SceneError
from app.io import files, reading
from app.io.digest import folder_sha256, json_sha256
from app.io.files import (
    OutputPathError,
    check_output_folder,
    check_output_path,
    current_umask,
    write_atomic,
    write_folder_atomic,
    write_json_atomic,
)
from app.io.lazy import lazy_exports
from app.io.reading import NotRegularFileError, check_regular_file, file_kind, open_regular
from app.io.stats import ci95, t95
from app.io.tables import columns


@pytest.fixture
def umask022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


# --- files.py: the umask -------------------------------------------------------------------------------


def test_current_umask_read_from_proc_and_by_setting(umask022, monkeypatch):
    assert current_umask() == 0o022

    def no_umask(mask):
        raise AssertionError("os.umask called although /proc/self/status says it")

    with monkeypatch.context() as m:
        m.setattr(files.os, "umask", no_umask)
        assert current_umask() == 0o022

    def no_proc(*args, **kwargs):
        raise OSError("no /proc")

    monkeypatch.setattr(files, "open", no_proc, raising=False)  # the fallback: set and restore under a lock
    assert current_umask() == 0o022
    assert os.umask(0o022) == 0o022  # and it was left as it was


# --- files.py: write_atomic ------------------------------------------------------------------------------


def test_write_atomic_exact_bytes_mode_and_no_temporary_left(tmp_path, umask022):
    out = tmp_path / "out.txt"
    seen = []

    def write(f):
        f.write("a\r\nb\nc")  # newline="": no translation of either ending
        seen.append(_listing(tmp_path))

    write_atomic(out, write)
    assert out.read_bytes() == b"a\r\nb\nc"
    assert stat.S_IMODE(out.stat().st_mode) == 0o644  # 0666 & ~0022, not mkstemp's 0600
    assert _listing(tmp_path) == ["out.txt"]
    (name,) = seen[0]  # while writing, only the temporary file is there, named after the target
    assert name.startswith(".out.txt.") and name.endswith(".tmp")


def test_write_atomic_binary_replaces_an_existing_file_whole(tmp_path):
    out = tmp_path / "out.bin"
    out.write_bytes(b"old content that is longer")
    write_atomic(str(out), lambda f: f.write(b"\x00\xffnew"), binary=True)
    assert out.read_bytes() == b"\x00\xffnew"
    assert _listing(tmp_path) == ["out.bin"]


def test_write_atomic_failing_part_way_keeps_the_old_file(tmp_path):
    out = tmp_path / "out.txt"
    out.write_text("old\n")

    def write(f):
        f.write("half of the new")
        raise KeyboardInterrupt  # a BaseException too

    with pytest.raises(KeyboardInterrupt):
        write_atomic(out, write)
    assert out.read_bytes() == b"old\n"
    assert _listing(tmp_path) == ["out.txt"]


def test_write_atomic_refusals(tmp_path):
    with pytest.raises(FileNotFoundError) as e:
        write_atomic(tmp_path / "nope" / "x.txt", lambda f: f.write("x"))
    assert str(e.value) == f"{tmp_path}/nope/x.txt: folder {tmp_path}/nope does not exist"
    (tmp_path / "d").mkdir()
    with pytest.raises(IsADirectoryError) as e:
        write_atomic(tmp_path / "d", lambda f: f.write("x"))
    assert str(e.value) == f"{tmp_path}/d: is a folder; give a file name"
    os.mkfifo(tmp_path / "fifo")
    with pytest.raises(OutputPathError) as e:
        write_atomic(tmp_path / "fifo", lambda f: f.write("x"))
    assert str(e.value) == f"{tmp_path}/fifo: is a FIFO (named pipe), not a regular file; give a file name"
    assert stat.S_ISFIFO(os.stat(tmp_path / "fifo").st_mode)
    assert _listing(tmp_path) == ["d", "fifo"]
    assert _listing(tmp_path / "d") == []


def test_write_atomic_relative_path_in_current_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write_atomic("rel.txt", lambda f: f.write("r"))
    assert (tmp_path / "rel.txt").read_bytes() == b"r"
    assert _listing(tmp_path) == ["rel.txt"]


def test_write_json_atomic_exact_text_and_failed_dump_keeps_old(tmp_path):
    out = tmp_path / "r.json"
    write_json_atomic(out, {"b": [1, 2], "a": "é"})
    assert out.read_bytes() == b'{\n  "b": [\n    1,\n    2\n  ],\n  "a": "\\u00e9"\n}\n'
    with pytest.raises(TypeError):
        write_json_atomic(out, {"x": 1, "y": object()})  # json.dump fails after writing part of the text
    assert out.read_bytes() == b'{\n  "b": [\n    1,\n    2\n  ],\n  "a": "\\u00e9"\n}\n'
    assert _listing(tmp_path) == ["r.json"]


def test_write_png_atomic_binary_png_at_dpi_then_closes(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    closed, saved = [], []

    class Fig:
        def savefig(self, f, **kwargs):
            saved.append(kwargs)
            f.write(b"\x89PNG\r\n")  # a binary file: bytes, not text

    fig = Fig()
    monkeypatch.setattr(plt, "close", closed.append)
    files.write_png_atomic(tmp_path / "p.png", fig)
    files.write_png_atomic(str(tmp_path / "q.png"), fig, dpi=50)
    assert saved == [{"format": "png", "dpi": 110}, {"format": "png", "dpi": 50}]
    assert (tmp_path / "p.png").read_bytes() == b"\x89PNG\r\n"
    assert closed == [fig, fig]
    with pytest.raises(FileNotFoundError):
        files.write_png_atomic(tmp_path / "no" / "p.png", fig)
    assert closed == [fig, fig, fig]  # closed even when the write is refused
    assert _listing(tmp_path) == ["p.png", "q.png"]


# --- files.py: check_output_path -------------------------------------------------------------------------


def test_check_output_path_refusals_word_for_word(tmp_path):
    (tmp_path / "d").mkdir()
    os.mkfifo(tmp_path / "fifo")
    cases = [
        (f"{tmp_path}/new/", None, f"{tmp_path}/new/: is a folder; give a file name"),
        (tmp_path / "d", "--out", f"--out {tmp_path}/d: is a folder; give a file name"),
        (
            tmp_path / "fifo",
            "-o",
            f"-o {tmp_path}/fifo: is a FIFO (named pipe), not a regular file; give a file name",
        ),
        ("/dev/null", None, "/dev/null: is a character device, not a regular file; give a file name"),
        (tmp_path / "no" / "x.csv", "--csv", f"--csv {tmp_path}/no/x.csv: folder {tmp_path}/no does not exist"),
        (tmp_path / "d" / "x" / "y", None, f"{tmp_path}/d/x/y: folder {tmp_path}/d/x does not exist"),
    ]
    for path, flag, message in cases:
        with pytest.raises(OutputPathError) as e:
            check_output_path(path, flag=flag)
        assert str(e.value) == message


def test_check_output_path_accepts_new_and_existing_files(tmp_path, monkeypatch):
    (tmp_path / "old.csv").write_text("x")
    assert check_output_path(tmp_path / "old.csv") is None
    assert check_output_path(str(tmp_path / "new.csv"), flag="--csv") is None
    monkeypatch.chdir(tmp_path)
    assert check_output_path("bare.csv") is None
    assert _listing(tmp_path) == ["old.csv"]  # a check writes nothing


def test_check_output_path_not_writable_asks_write_and_search(tmp_path, monkeypatch):
    asked = []

    def access(path, mode):
        asked.append((str(path), mode))
        return False

    monkeypatch.setattr(files.os, "access", access)  # root can write anywhere: ask the module's question
    with pytest.raises(OutputPathError) as e:
        check_output_path(tmp_path / "x.csv", flag="--csv")
    assert str(e.value) == f"--csv {tmp_path}/x.csv: folder {tmp_path} is not writable"
    assert asked == [(str(tmp_path), os.W_OK | os.X_OK)]


# --- files.py: check_output_folder and write_folder_atomic -----------------------------------------------


def test_check_output_folder_refusals_word_for_word(tmp_path):
    (tmp_path / "f.txt").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "r1.prg").mkdir()
    os.mkfifo(tmp_path / "out" / "manifest.json")
    cases = [
        (tmp_path / "dangling", None, (), f"{tmp_path}/dangling: is a link to nothing; give a folder"),
        (
            tmp_path / "f.txt",
            "--out",
            (),
            f"--out {tmp_path}/f.txt: is a file; a several-robot run writes a folder (one program per robot)",
        ),
        (
            tmp_path / "out",
            "-o",
            ["ok.prg", "r1.prg"],
            f"-o {tmp_path}/out: r1.prg in it is a folder, not a file it can replace",
        ),
        (
            tmp_path / "out",
            None,
            ("manifest.json",),
            f"{tmp_path}/out: manifest.json in it is a FIFO (named pipe), not a file it can replace",
        ),
        (tmp_path / "no" / "new", "--out", (), f"--out {tmp_path}/no/new: folder {tmp_path}/no does not exist"),
    ]
    for path, flag, names, message in cases:
        with pytest.raises(OutputPathError) as e:
            check_output_folder(path, flag=flag, names=names)
        assert str(e.value) == message
    assert check_output_folder(tmp_path / "out", names=["ok.prg"]) is None
    assert check_output_folder(tmp_path / "new") is None


def test_check_output_folder_not_writable_asks_the_folder_or_its_parent(tmp_path, monkeypatch):
    (tmp_path / "out").mkdir()
    asked = []

    def access(path, mode):
        asked.append((str(path), mode))
        return False

    monkeypatch.setattr(files.os, "access", access)
    for path, flag, message in [
        (tmp_path / "out", "--out", f"--out {tmp_path}/out: is not writable"),
        (tmp_path / "new", None, f"{tmp_path}/new: is not writable"),
    ]:
        with pytest.raises(OutputPathError) as e:
            check_output_folder(path, flag=flag)
        assert str(e.value) == message
    assert asked == [(f"{tmp_path}/out", os.W_OK | os.X_OK), (str(tmp_path), os.W_OK | os.X_OK)]


def test_write_folder_atomic_new_folder_whole_with_mode(tmp_path, umask022):
    out = tmp_path / "progs"
    write_folder_atomic(out, {"r1.prg": "A\r\n", "manifest.json": "{}\n"}, last="manifest.json")
    assert _listing(tmp_path) == ["progs"]  # no temporary folder left beside it
    assert _listing(out) == ["manifest.json", "r1.prg"]
    assert (out / "r1.prg").read_bytes() == b"A\r\n"
    assert (out / "manifest.json").read_bytes() == b"{}\n"
    assert stat.S_IMODE(out.stat().st_mode) == 0o755  # 0777 & ~0022, not mkdtemp's 0700
    assert stat.S_IMODE((out / "r1.prg").stat().st_mode) == 0o644


def test_write_folder_atomic_failing_new_folder_leaves_nothing(tmp_path):
    with pytest.raises(FileNotFoundError):
        write_folder_atomic(tmp_path / "progs", {"a.prg": "A", "sub/b.prg": "B"}, last="a.prg")
    assert _listing(tmp_path) == []


def test_write_folder_atomic_existing_folder_manifest_last(tmp_path, monkeypatch):
    out = tmp_path / "progs"
    out.mkdir()
    (out / "r1.prg").write_text("old r1")
    (out / "keep.txt").write_text("keep")
    order = []
    replace = os.replace

    def recording(src, dst):
        order.append(os.path.basename(dst))
        replace(src, dst)

    monkeypatch.setattr(files.os, "replace", recording)
    write_folder_atomic(out, {"manifest.json": "M", "r1.prg": "R1", "r2.prg": "R2"}, last="manifest.json")
    assert order == ["r1.prg", "r2.prg", "manifest.json"]
    assert _listing(out) == ["keep.txt", "manifest.json", "r1.prg", "r2.prg"]
    assert [(out / n).read_text() for n in _listing(out)] == ["keep", "M", "R1", "R2"]


def test_write_folder_atomic_refusals_before_any_write(tmp_path):
    out = tmp_path / "progs"
    out.mkdir()
    (out / "r1.prg").write_text("old")
    (out / "r2.prg").mkdir()
    with pytest.raises(OutputPathError) as e:
        write_folder_atomic(out, {"r1.prg": "new", "r2.prg": "new"}, last="r1.prg")
    assert str(e.value) == f"{out}: r2.prg in it is a folder, not a file it can replace"
    assert (out / "r1.prg").read_text() == "old"
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    with pytest.raises(OutputPathError) as e:
        write_folder_atomic(tmp_path / "dangling", {"a": "A"}, last="a")
    assert str(e.value) == f"{tmp_path}/dangling: is a link to nothing; give a folder"
    assert _listing(tmp_path) == ["dangling", "progs"]


# --- digest.py ---------------------------------------------------------------------------------------------


def test_json_sha256_is_of_canonical_text():
    expected = hashlib.sha256('{"a":"é","b":[1,2.5,null]}'.encode()).hexdigest()
    assert json_sha256({"b": [1, 2.5, None], "a": "é"}) == expected
    with pytest.raises(ValueError):
        json_sha256({"x": math.nan})


def test_folder_sha256_against_hashlib(tmp_path):
    root = tmp_path / "in"
    (root / "sub").mkdir(parents=True)
    (root / ".git").mkdir()
    (root / "b.txt").write_bytes(b"bee")
    (root / "a.txt").write_bytes(b"")
    (root / "sub" / "c.bin").write_bytes(b"\x00\x01")
    (root / ".swap").write_bytes(b"skipped")
    (root / ".git" / "HEAD").write_bytes(b"skipped too")
    os.mkfifo(root / "pipe")  # not opened, so it cannot hang, and does not count
    (root / "gone").symlink_to(root / "nowhere")
    (root / "sub" / "up").symlink_to(root)  # a link back up the tree: walked once
    expected = hashlib.sha256(b"a.txt\x000\x00" + b"b.txt\x003\x00bee" + b"sub/c.bin\x002\x00\x00\x01")
    assert folder_sha256(root) == expected.hexdigest()
    assert folder_sha256(str(root)) == expected.hexdigest()
    copy = tmp_path / "copy"  # same names and bytes elsewhere: the same digest
    (copy / "sub").mkdir(parents=True)
    (copy / "a.txt").write_bytes(b"")
    (copy / "b.txt").write_bytes(b"bee")
    (copy / "sub" / "c.bin").write_bytes(b"\x00\x01")
    assert folder_sha256(copy) == expected.hexdigest()
    (copy / "sub" / "c.bin").rename(copy / "sub" / "d.bin")  # a renamed file is another input
    renamed = hashlib.sha256(b"a.txt\x000\x00" + b"b.txt\x003\x00bee" + b"sub/d.bin\x002\x00\x00\x01")
    assert folder_sha256(copy) == renamed.hexdigest()


def test_folder_sha256_linked_folder_counts_once_and_large_file_whole(tmp_path):
    root = tmp_path / "in"
    (root / "zdata").mkdir(parents=True)
    big = bytes(range(256)) * (4096 + 3)  # over a MB: read in several chunks
    (root / "zdata" / "big").write_bytes(big)
    (root / "alias").symlink_to(root / "zdata")  # walked first (sorted), so zdata is the copy skipped
    expected = hashlib.sha256(f"alias/big\0{len(big)}\0".encode() + big).hexdigest()
    assert folder_sha256(root) == expected
    assert hashlib.sha256(b"").hexdigest() == folder_sha256(tmp_path / "in" / "zdata" / "nothing-here")


# --- reading.py --------------------------------------------------------------------------------------------


def test_file_kind_names_every_mode():
    assert file_kind(0o100644) == "a regular file"
    assert file_kind(0o040755) == "a folder"
    assert file_kind(0o010644) == "a FIFO (named pipe)"
    assert file_kind(0o020666) == "a character device"
    assert file_kind(0o060660) == "a block device"
    assert file_kind(0o140755) == "a socket"
    assert file_kind(0o120777) == "not a file"  # a link's own mode
    assert file_kind(0) == "not a file"


def test_open_regular_reads_a_file_blocking(tmp_path):
    p = tmp_path / "f.bin"
    p.write_bytes(b"\x00abc\n")
    with open_regular(p) as f:
        assert os.get_blocking(f.fileno()) is True
        assert f.read() == b"\x00abc\n"
    with open_regular(str(p)) as f:
        assert f.read(2) == b"\x00a"


def test_open_regular_refuses_fifo_and_folder_and_closes(tmp_path):
    os.mkfifo(tmp_path / "fifo")
    fds = len(os.listdir("/proc/self/fd"))
    for path, kind in [(tmp_path / "fifo", "a FIFO (named pipe)"), (tmp_path, "a folder")]:
        with pytest.raises(NotRegularFileError) as e:
            open_regular(path)
        assert isinstance(e.value, OSError)
        assert str(e.value) == f"{path}: is {kind}, not a regular file"
        assert e.value.kind == kind
    with pytest.raises(NotRegularFileError) as e:
        open_regular("/dev/null")
    assert str(e.value) == "/dev/null: is a character device, not a regular file"
    assert len(os.listdir("/proc/self/fd")) == fds  # no descriptor left open by a refusal
    with pytest.raises(FileNotFoundError):
        open_regular(tmp_path / "missing")


def test_check_regular_file(tmp_path):
    (tmp_path / "f").write_text("x")
    os.mkfifo(tmp_path / "fifo")
    assert check_regular_file(tmp_path / "f", SceneError) is None
    assert check_regular_file(tmp_path / "missing", SceneError) is None  # left to the library's own message
    assert check_regular_file("a\0b", SceneError) is None
    with pytest.raises(SceneError) as e:
        check_regular_file(tmp_path / "fifo", SceneError)
    assert str(e.value) == f"{tmp_path}/fifo: is a FIFO (named pipe), not a regular file"
    with pytest.raises(SceneError) as e:
        check_regular_file(str(tmp_path), SceneError)
    assert str(e.value) == f"{tmp_path}: is a folder, not a regular file"


# --- tables.py, stats.py, lazy.py -------------------------------------------------------------------------


def test_columns_exact_text():
    lines = columns(["id", "n", "reason"], [["a", "10", "too far"], ["bbb", "7", ""]], "lrl")
    assert lines == ["id    n  reason", "a    10  too far", "bbb   7"]
    assert columns(["x", "yy"], [["abc", "d"]], "rr", gap=1) == ["  x yy", "abc  d"]
    assert columns(["h"], [], "l") == ["h"]
    for header, rows, align in [(["a", "b"], [["1", "2"]], "l"), (["a", "b"], [["1"]], "ll")]:
        with pytest.raises(ValueError) as e:
            columns(header, rows, align)
        assert str(e.value) == "every row needs one cell per column, and one alignment per column"


def test_t95_and_ci95():
    assert t95(1) == pytest.approx(12.706204736, abs=1e-8)
    assert t95(2) == pytest.approx(4.302652730, abs=1e-8)
    assert isinstance(t95(2), float)
    for df in (0, -3):
        with pytest.raises(ValueError) as e:
            t95(df)
        assert str(e.value) == f"degrees of freedom must be >= 1, got {df}"
    assert ci95([]) is None
    assert ci95([5.0]) is None
    # [1, 2, 3]: mean 2, sample sd 1, so 4.302652730 * 1 / sqrt(3)
    assert ci95([1.0, 2.0, 3.0]) == pytest.approx(2.484137709, abs=1e-8)
    # [2, 4]: sd sqrt(2), so 12.706204736 * sqrt(2) / sqrt(2)
    assert ci95([2.0, 4.0]) == pytest.approx(12.706204736, abs=1e-8)


def test_lazy_exports():
    getattr_, names = lazy_exports("app.io", {"file_kind": "reading", "columns": "tables"})
    assert names == ["columns", "file_kind"]
    assert getattr_("file_kind") is reading.file_kind
    assert getattr_("columns") is columns
    with pytest.raises(AttributeError) as e:
        getattr_("reading")
    assert str(e.value) == "module 'app.io' has no attribute 'reading'"
