"""hexlib.data: one rule for where the data lives, and the archive extraction's refusals."""

import tarfile
from pathlib import Path

import pytest

import hexlib.data as D
from hexlib.data.__main__ import extract

ROOT = Path(__file__).resolve().parents[1]


def test_the_rule_env_then_checkout(monkeypatch, tmp_path):
    monkeypatch.delenv(D.DATA_ENV, raising=False)
    assert D.data_dir() == D.checkout_data_dir() == ROOT / "data"
    monkeypatch.setenv(D.DATA_ENV, str(tmp_path))
    assert D.data_dir() == tmp_path
    assert "HEXLIB_DATA_DIR" in D.data_rule() and str(tmp_path) in D.data_rule()


def test_extract_refuses_the_package_and_non_archives(tmp_path):
    with pytest.raises(ValueError, match="installed package"):
        extract(tmp_path / "x.tar.gz", Path(D.__file__).resolve().parent)
    (tmp_path / "junk.tar.gz").write_text("not an archive")
    with pytest.raises(ValueError, match="cannot be read as a data archive"):
        extract(tmp_path / "junk.tar.gz", tmp_path / "out")
    other = tmp_path / "other.tar.gz"
    with tarfile.open(other, "w:gz") as tar:
        tar.add(__file__, arcname="elsewhere/test.py")
    with pytest.raises(ValueError, match="holds no data/ folder"):
        extract(other, tmp_path / "out")
