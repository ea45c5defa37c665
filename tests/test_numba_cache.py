"""The numba cache guard: a module's cache files go when a source it compiled from changes."""

from pathlib import Path

from dextgen_ctrl.numba_cache import drop_stale


def _cache(tmp: Path) -> Path:
    cache = tmp / "__pycache__"
    cache.mkdir()
    for name in ("period.control_period-1.py311.nbi", "period.control_period-1.py311.1.nbc",
                 "other.f-1.py311.nbi", "period.cpython-311.pyc"):
        (cache / name).write_text("x")
    return cache


def test_the_cache_stays_while_the_sources_stay_and_goes_when_one_changes(tmp_path):
    cache = _cache(tmp_path)
    src, dep = tmp_path / "period.py", tmp_path / "lie.py"
    src.write_text("a = 1\n")
    dep.write_text("b = 1\n")
    assert drop_stale(cache, ["period"], [src, dep])  # no stamp yet: dropped, stamp written
    assert not any(cache.glob("period.*.nb*")) and (cache / "other.f-1.py311.nbi").exists()
    assert (cache / "period.cpython-311.pyc").exists()  # only numba's files
    (cache / "period.control_period-1.py311.nbi").write_text("x")  # numba writes its cache again
    assert not drop_stale(cache, ["period"], [src, dep])  # same sources: kept
    assert (cache / "period.control_period-1.py311.nbi").exists()
    dep.write_text("b = 2\n")  # a callee's file changed
    assert drop_stale(cache, ["period"], [src, dep])
    assert not (cache / "period.control_period-1.py311.nbi").exists()
    assert (cache / "other.f-1.py311.nbi").exists()


def test_an_unreadable_source_leaves_the_cache_alone(tmp_path):
    cache = _cache(tmp_path)
    assert not drop_stale(cache, ["period"], [tmp_path / "missing.py"])
    assert (cache / "period.control_period-1.py311.nbi").exists()
