"""The committed MJCF files are current, self-contained and load on their own."""

from __future__ import annotations

import mujoco
import pytest

from models.mjcf_gen import MJCF_DIR, generated_files


@pytest.mark.parametrize("name", sorted(generated_files()))
def test_committed_file_matches_the_generator(name: str) -> None:
    path = MJCF_DIR / name
    assert path.is_file(), f"{path} is missing: run `python -m models.mjcf_gen`"
    assert path.read_text(encoding="utf-8") == generated_files()[name], (
        f"{path} is stale: run `python -m models.mjcf_gen` after changing models/params.py"
    )


@pytest.mark.parametrize("name", sorted(generated_files()))
def test_each_file_compiles_on_its_own(name: str) -> None:
    model = mujoco.MjModel.from_xml_path(str(MJCF_DIR / name))
    assert model.nbody >= 1


def test_files_reference_nothing_outside_the_repository() -> None:
    for name, text in generated_files().items():
        assert "file=" not in text, name  # no meshes or textures to fetch
        assert "http" not in text, name
