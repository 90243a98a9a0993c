"""The package's promises: a light root import, a light CLI start-up, a report writer."""

import subprocess
import sys

import pytest

from sensorimotor.viz import Figure, Metric, Section, write_report

HEAVY = ("torch", "matplotlib", "cv2", "onnxruntime", "scipy", "shapely")


def _modules_after(code: str) -> set[str]:
    out = subprocess.run([sys.executable, "-c", code + "\nimport sys\n"
                          "print('\\n'.join(sys.modules))"],
                         capture_output=True, text=True, check=True).stdout
    return set(out.split())


def test_root_import_is_light():
    loaded = _modules_after("import sensorimotor")
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))


def test_cli_help_is_light():
    loaded = _modules_after("from sensorimotor.cli import _build_parser\n_build_parser()")
    assert not loaded & {"torch", "matplotlib", "onnxruntime", "shapely"}, \
        sorted(loaded & set(HEAVY))


def test_report_has_sections_metrics_and_figures(tmp_path):
    (tmp_path / "a.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    section = Section(title="Camera <calibration>", summary="what & why",
                      figures=[Figure("a.png", "corners")],
                      metrics=[Metric("RMS", "0.2 px", "0.41 px", "<= 0.30 px", True),
                               Metric("time", "3 s", passed=False)])
    index = write_report([section], tmp_path)
    page = index.read_text()
    assert "Camera &lt;calibration&gt;" in page and "what &amp; why" in page
    assert "<img src='a.png'" in page and 'class="pass"' in page and 'class="fail"' in page


def test_report_refuses_a_missing_figure(tmp_path):
    section = Section(title="x", summary="y", figures=[Figure("missing.png", "z")])
    with pytest.raises(FileNotFoundError, match=r"missing\.png"):
        write_report([section], tmp_path)


@pytest.mark.parametrize("package", ["camera", "cable", "graspnet", "tracking", "planning",
                                     "sim"])
def test_every_public_name_resolves(package):
    import importlib

    module = importlib.import_module(f"sensorimotor.{package}")
    missing = [name for name in module.__all__ if getattr(module, name, None) is None]
    assert not missing
