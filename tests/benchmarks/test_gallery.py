import json

import pytest

from benchmarks.gallery import FULL, QUICK, GalleryGrid, caption, main, make_gallery


def test_grids_are_valid_and_refuse_empty():
    assert QUICK.steps < FULL.steps
    with pytest.raises(ValueError, match="needs agents"):
        GalleryGrid((), ("test-lissajous",), (0,), 10)
    with pytest.raises(ValueError, match="steps"):
        GalleryGrid(("pid",), ("test-lissajous",), (0,), 1)


def test_captions_name_the_scenario_or_metric():
    assert caption("trajectories_test-lissajous")[0] == "Paths on `test-lissajous`"
    assert caption("profile_rms_pos_err_m")[0] == "Performance profile: `rms_pos_err_m`"
    assert caption("other")[0] == "`other`"


def test_gallery_of_a_tiny_real_run(tmp_path):
    out = tmp_path / "gallery"
    out.mkdir()
    (out / "stale.png").write_bytes(b"old")  # replaced, not kept
    grid = GalleryGrid(("pid", "ideal"), ("test-lissajous",), (0,), 20)
    written = make_gallery(out, grid, "cmd", run_dir=tmp_path / "run")
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["episodes"] == 2 and manifest["command"] == "cmd"
    assert [f["file"] for f in manifest["figures"]] == [p.name for p in written]
    assert written[0].name == "trajectories_test-lissajous.png"
    assert "error_test-lissajous.png" in {p.name for p in written}
    assert not (out / "stale.png").exists()
    assert sorted(p.name for p in out.iterdir()) == sorted(
        [p.name for p in written] + ["manifest.json"]
    )
    assert all(p.read_bytes().startswith(b"\x89PNG") for p in written)
    assert (tmp_path / "run" / "manifest.json").is_file()  # --run-dir keeps the run


def test_main_writes_into_out(tmp_path, monkeypatch):
    import benchmarks.gallery as gallery

    monkeypatch.setattr(gallery, "QUICK", GalleryGrid(("pid",), ("test-lissajous",), (0,), 10))
    assert main(["--quick", "--out", str(tmp_path / "g")]) == 0
    data = json.loads((tmp_path / "g" / "manifest.json").read_text())
    assert data["command"] == f"python -m benchmarks.gallery --quick --out {tmp_path / 'g'}"
