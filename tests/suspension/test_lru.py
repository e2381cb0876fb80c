"""The bounded mapping the toolkit's caches share (suspension/lru.py)."""

from suspension.lru import LeastRecentlyUsed


def test_the_entry_used_least_recently_goes_first():
    kept = LeastRecentlyUsed(2)
    kept.put("a", 1)
    kept.put("b", 2)
    assert kept.get("a") == 1  # "a" is now the newer
    kept.put("c", 3)
    assert "b" not in kept and kept.get("a") == 1 and kept.get("c") == 3 and len(kept) == 2
    kept.put("a", 10)  # written again: newest, replaced
    kept.put("d", 4)
    assert "c" not in kept and kept.get("a") == 10
    assert kept.pop("a") == 10 and "a" not in kept and kept.pop("a", "none") == "none"
    assert kept.get("zzz", "default") == "default"


def test_make_is_called_only_for_a_missing_key_and_a_none_value_is_kept():
    kept, calls = LeastRecentlyUsed(3), []

    def make():
        calls.append(1)
        return None

    assert kept.get_or_make("k", make) is None and kept.get_or_make("k", make) is None
    assert len(calls) == 1
    assert LeastRecentlyUsed(0).max_size == 1  # at least one entry
