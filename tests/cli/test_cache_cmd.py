"""``fprlog cache``: the kernel folder shown, and cleared."""

from fprlog.cli import main


def test_cache_shows_the_folder_and_clears_it(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FPRLOG_CACHE_DIR", str(tmp_path / "c"))
    from fprlog.jit import cache_dir

    folder = cache_dir()
    assert main(["cache"]) == 0
    assert capsys.readouterr().out.strip() == f"{folder} (empty: the next run compiles (~10 s))"
    (folder / "m").mkdir(parents=True)
    (folder / "m" / "k.nbi").write_bytes(b"x" * 2000)
    assert main(["cache"]) == 0
    assert capsys.readouterr().out.strip() == f"{folder} (1 file, 0.0 MB)"
    assert main(["cache", "--clear"]) == 0
    assert capsys.readouterr().out.strip() == f"cleared {folder} (1 file, 0.0 MB)"
    assert not folder.exists()
