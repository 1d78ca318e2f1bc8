import cv2
import numpy as np
import pytest
from nighttrack.enhancers import build_enhancer
from nighttrack.enhancers.apply import enhance_frame

from nighttrack.cli import main


@pytest.fixture
def dark_frame():
    rng = np.random.default_rng(0)
    return (rng.random((24, 30, 3)) * 40).astype(np.uint8)


def test_enhance_image_folder_and_video(tmp_path, dark_frame, capsys):
    img = tmp_path / "a.png"
    cv2.imwrite(str(img), dark_frame)
    assert main(["enhance", "--enhancer", "gamma", str(img), str(tmp_path / "out.png")]) == 0
    out = cv2.imread(str(tmp_path / "out.png"))
    assert out.shape == dark_frame.shape and out.mean() > dark_frame.mean() + 20

    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"{i:04d}.jpg"), dark_frame)
    assert (
        main(["enhance", "--enhancer", "clahe", "-o", "clip_limit=3", str(folder), str(tmp_path / "o")]) == 0
    )
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["0000.jpg", "0001.jpg", "0002.jpg"]

    video = tmp_path / "v.avi"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"MJPG"), 10, (30, 24))
    for _ in range(4):
        writer.write(dark_frame)
    writer.release()
    assert main(["enhance", "--enhancer", "gamma", str(video), str(tmp_path / "e.avi")]) == 0
    cap = cv2.VideoCapture(str(tmp_path / "e.avi"))
    frames = 0
    while cap.read()[0]:
        frames += 1
    assert frames == 4
    assert not list(tmp_path.glob(".e.tmp*"))
    capsys.readouterr()


def test_odd_images_are_converted(tmp_path, dark_frame):
    gray = tmp_path / "g.png"
    cv2.imwrite(str(gray), dark_frame[:, :, 0])
    deep = tmp_path / "d.png"
    cv2.imwrite(str(deep), dark_frame.astype(np.uint16) * 257)
    rgba = tmp_path / "r.png"
    cv2.imwrite(str(rgba), np.dstack([dark_frame, np.full(dark_frame.shape[:2], 255, np.uint8)]))
    for src in (gray, deep, rgba):
        assert main(["enhance", "--enhancer", "none", str(src), str(tmp_path / f"o_{src.name}")]) == 0
        out = cv2.imread(str(tmp_path / f"o_{src.name}"), cv2.IMREAD_UNCHANGED)
        assert out.shape == (24, 30, 3) and out.dtype == np.uint8
    assert np.array_equal(cv2.imread(str(tmp_path / "o_d.png")), dark_frame)


def test_enhance_errors(tmp_path, capsys):
    assert (
        main(["enhance", "--enhancer", "gamma", str(tmp_path / "missing.png"), str(tmp_path / "o.png")]) == 2
    )
    assert "input not found" in capsys.readouterr().err
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    assert main(["enhance", "--enhancer", "gamma", str(bad), str(tmp_path / "o.png")]) == 2
    assert "unreadable image" in capsys.readouterr().err
    assert (
        main(["enhance", "--enhancer", "dce", "--weights", str(tmp_path / "w.pth"), str(bad), "o.png"]) == 2
    )
    assert "weights file not found" in capsys.readouterr().err


def test_enhance_frame_none_is_identity(dark_frame):
    assert np.array_equal(enhance_frame(build_enhancer("none"), dark_frame), dark_frame)


@pytest.mark.parametrize("target", ["{d}", "{d}/", "{d}/out", "{d}/../frames"])
def test_enhance_never_writes_into_its_own_input(tmp_path, dark_frame, capsys, target):
    folder = tmp_path / "frames"
    folder.mkdir()
    cv2.imwrite(str(folder / "0000.png"), dark_frame)
    before = (folder / "0000.png").read_bytes()
    assert main(["enhance", "--enhancer", "gamma", str(folder), target.format(d=folder)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "inputs are never overwritten" in err[0]
    assert (
        sorted(p.name for p in folder.iterdir()) == ["0000.png"]
        and (folder / "0000.png").read_bytes() == before
    )
    # the same for a single image written onto itself (as a file or as its folder)
    for dst in (folder / "0000.png", folder):
        assert main(["enhance", "--enhancer", "gamma", str(folder / "0000.png"), str(dst)]) == 2
        assert "inputs are never overwritten" in capsys.readouterr().err
    assert (folder / "0000.png").read_bytes() == before
