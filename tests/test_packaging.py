"""A non-editable install works without the source tree: the wheel carries the Hydra
configurations (conf/, inside the package as tsloco/conf), the reference library and
the shipped policies."""

from __future__ import annotations

import pathlib
import subprocess
import sys
import zipfile

ROOT = pathlib.Path(__file__).resolve().parents[1]


def test_the_wheel_carries_every_configuration_and_the_data(tmp_path):
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path)], check=True, cwd=tmp_path)
    names = set(zipfile.ZipFile(next(tmp_path.glob("tsloco-*.whl"))).namelist())
    conf = {"tsloco/conf/" + p.relative_to(ROOT / "conf").as_posix() for p in (ROOT / "conf").rglob("*.yaml")}
    assert len(conf) >= 15 and conf <= names, sorted(conf - names)
    data = {"tsloco/" + p.relative_to(ROOT / "tsloco").as_posix()
            for p in (ROOT / "tsloco" / "data").rglob("*") if p.is_file()}
    assert "tsloco/data/references.npz" in data and data <= names, sorted(data - names)


def test_the_package_reads_its_configurations_through_the_package_path():
    from tsloco.defaults import CONF_DIR

    assert pathlib.Path(CONF_DIR).resolve() == (ROOT / "conf").resolve()
    assert (pathlib.Path(CONF_DIR) / "train.yaml").is_file()
