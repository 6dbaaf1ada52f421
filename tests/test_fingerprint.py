"""One fingerprint of a body: the same for two files of one body, another for another body; carried by files."""

from __future__ import annotations

from kneewalker.planning import Gait
from kneewalker.walker import Biped, LRUCache, Simulator, body_fingerprint, urdf_variant


def test_the_fingerprint_follows_the_body_not_the_file(biped, tmp_path):
    copy = Biped.from_urdf(urdf_variant(biped.urdf_path, output=tmp_path / "copy.urdf"))
    heavier = Biped.from_urdf(urdf_variant(biped.urdf_path, mass_scale=1.1, output=tmp_path / "heavy.urdf"))
    longer = Biped.from_urdf(urdf_variant(biped.urdf_path, length_scale=1.05, output=tmp_path / "long.urdf"))
    assert body_fingerprint(copy) == body_fingerprint(biped)
    assert body_fingerprint(heavier) != body_fingerprint(biped)
    # Without the inertias what is left is the geometry: the compiled loops of a heavier body are the same code.
    assert body_fingerprint(heavier, inertias=False) == body_fingerprint(biped, inertias=False)
    assert body_fingerprint(longer, inertias=False) != body_fingerprint(biped, inertias=False)


def test_gait_and_result_files_carry_the_fingerprint(biped, default_gait, tmp_path):
    assert default_gait.body == body_fingerprint(biped)
    assert Gait.load(default_gait.save(tmp_path / "g.json")).body == default_gait.body
    from kneewalker.control import ComputedTorque

    result = Simulator(biped, ComputedTorque(biped.dynamics_model(), default_gait),
                       step_time=default_gait.step_time).run(1)
    assert result.info.model_body == result.info.plant_body == default_gait.body


def test_lru_cache_keeps_the_most_recently_used():
    cache: LRUCache[str, int] = LRUCache(2)
    cache.put("a", 1)
    cache.put("b", 2)
    assert cache.get("a") == 1  # now the most recent
    cache.put("c", 3)
    assert list(cache) == ["a", "c"] and cache.get("b") is None
    assert cache.get_or_make("d", lambda: 4) == 4 and list(cache) == ["c", "d"]
