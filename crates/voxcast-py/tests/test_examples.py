"""The examples run: the README's script (its picture) and the notebook's code cells."""

import json
import pathlib
import runpy
import sys

EXAMPLES = pathlib.Path(__file__).resolve().parents[1] / "examples"


def test_the_readme_script_writes_its_picture(tmp_path, monkeypatch):
    out = tmp_path / "gyroid.png"
    monkeypatch.setattr(sys, "argv", ["gyroid.py", str(out)])
    runpy.run_path(str(EXAMPLES / "gyroid.py"), run_name="__main__")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_notebook_cells_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    notebook = json.loads((EXAMPLES / "quickstart.ipynb").read_text())
    scope: dict = {}
    for cell in notebook["cells"]:
        if cell["cell_type"] == "code":
            exec(compile("".join(cell["source"]), "quickstart.ipynb", "exec"), scope)
    assert (tmp_path / "orbit.gif").read_bytes().startswith(b"GIF89a")
    assert scope["ct"].info()["dims"] == [128, 128, 128]
