"""The level-set presets and their one registry."""

from __future__ import annotations

from dataclasses import replace

import pytest

from pe_ros.core.level_set import PRESETS, LevelSetSettings, preset


def test_registry_names_each_preset_once_in_order() -> None:
    assert list(PRESETS) == ["fast", "default", "accurate"]
    for name, build in PRESETS.items():
        assert build() == getattr(LevelSetSettings, name)()
    with pytest.raises(TypeError):
        PRESETS["mine"] = LevelSetSettings.default  # type: ignore[index]


def test_preset_applies_overrides_and_names_the_known_ones() -> None:
    assert preset("fast", grid_shape=51) == replace(LevelSetSettings.fast(), grid_shape=51)
    assert preset("default") == LevelSetSettings()
    with pytest.raises(ValueError, match=r"unknown preset 'slow' \(known: fast, default, "
                                         r"accurate\)"):
        preset("slow")
    with pytest.raises(ValueError, match="cfl"):
        preset("accurate", cfl=2.0)
