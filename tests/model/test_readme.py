"""The README's "Authoring worlds in Python" example runs, validates clean and saves both forms."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_readme_authoring_example(tmp_path):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Authoring worlds in Python", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                          env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout == ""  # no validation issue printed
    assert (tmp_path / "spinner.hwb").stat().st_size > 0
    assert (tmp_path / "spinner.hwt").read_text(encoding="utf-8").startswith("hwt ")
    from hwtool.api import read_scene
    from hwtool.model.validate import validate
    assert validate(read_scene(tmp_path / "spinner.hwb")) == []
