"""Stable object ids seen from Python: a render's objectid values are the MurmurHash3
of the object names (checked with the independent tests/murmur3_reference.py), the
manifest says so, and merging renders keeps one id per name."""

import sys
from pathlib import Path

import deepref

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from murmur3_reference import murmur3_32  # noqa: E402


def test_render_ids_are_the_hashes_of_their_names(renders):
    for name in ("demo", "volume_object"):
        img = deepref.read(str(renders[name]))
        assert img.id_hash_schemes == {"objectid": "MurmurHash3_32"}
        table = img.id_manifest["objectid"]
        assert table, name
        for oid, text in table.items():
            assert oid == murmur3_32(text.encode()), (name, oid, text)
        ids = img.table()["objectid"]
        assert len(ids) == img.total_samples
        assert set(int(v) for v in ids) <= set(table) | {0}


def test_merged_renders_keep_one_id_per_name(renders):
    a, b = deepref.read(str(renders["demo"])), deepref.read(str(renders["volume_object"]))
    merged = deepref.merge([a, b, a], remap_ids=True)
    both = dict(a.id_manifest["objectid"])
    both.update(b.id_manifest["objectid"])
    assert merged.id_manifest["objectid"] == both
    assert len(set(both.values())) == len(both)
    assert merged.id_hash_schemes == {"objectid": "MurmurHash3_32"}
