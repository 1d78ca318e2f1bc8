"""``split_of`` on hostile manifests: a one-line InputContractError naming the folder or the file."""

from __future__ import annotations

import json

import pytest
from nighttrack.synthdark import split_of, split_roles
from nighttrack.synthdark.cache import MANIFEST

from nighttrack.errors import InputContractError


def _manifest(folder, data) -> None:
    folder.mkdir()
    (folder / MANIFEST).write_text(json.dumps(data))


def test_a_generated_manifest_gives_its_seed_and_role(tmp_path):
    seed, role = next(iter(split_roles().items()))
    _manifest(tmp_path / "s", {"generator": "nighttrack.synthdark.generate_benchmark", "seed": seed})
    assert split_of(tmp_path / "s") == (seed, role)


def test_a_list_manifest_is_not_a_synthdark_folder(tmp_path):
    _manifest(tmp_path / "s", [])
    with pytest.raises(InputContractError, match="not a generated SynthDark folder") as info:
        split_of(tmp_path / "s")
    assert "\n" not in str(info.value)


def test_a_manifest_that_is_a_directory_is_not_a_synthdark_folder(tmp_path):
    (tmp_path / "s" / MANIFEST).mkdir(parents=True)
    with pytest.raises(InputContractError, match="not a generated SynthDark folder") as info:
        split_of(tmp_path / "s")
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("seed", ["seven", 3.5, True, None, [1]])
def test_a_seed_that_is_not_an_integer_is_refused_naming_the_file(tmp_path, seed):
    _manifest(tmp_path / "s", {"generator": "nighttrack.synthdark.generate_benchmark", "seed": seed})
    with pytest.raises(InputContractError, match="expected an integer") as info:
        split_of(tmp_path / "s")
    assert str(tmp_path / "s" / MANIFEST) in str(info.value)
    assert "\n" not in str(info.value)


def test_no_manifest_says_how_to_make_one(tmp_path):
    (tmp_path / "s").mkdir()
    with pytest.raises(InputContractError, match=f"no {MANIFEST}.*synth-benchmark"):
        split_of(tmp_path / "s")
