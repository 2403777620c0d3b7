"""`generate` removes only files it can prove it wrote: inside OUT, listed in its own manifest,
with the recorded content hash. A manifest naming anything else deletes nothing."""

from __future__ import annotations

import hashlib
import json

from lieavg.runtime.commands.generate import MANIFEST, write_outputs


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def test_a_hostile_manifest_deletes_nothing_outside(tmp_path):
    out, outside = tmp_path / "gen", tmp_path / "victim.txt"
    out.mkdir()
    outside.write_bytes(b"precious")
    (tmp_path / "elsewhere").mkdir()
    linked = tmp_path / "elsewhere" / "linked.txt"
    linked.write_bytes(b"also precious")
    (out / "link.txt").symlink_to(linked)
    (out / "ours_stale.c").write_bytes(b"old generated code")
    (out / "edited.c").write_bytes(b"edited by the user")
    old = {
        "generator": "lieavg 0.1.0",
        "files": {
            "../victim.txt": _sha(b"precious"),
            str(outside): _sha(b"precious"),
            "link.txt": _sha(b"also precious"),
            "ours_stale.c": _sha(b"old generated code"),
            "edited.c": _sha(b"what the generator wrote"),
        },
    }
    (out / MANIFEST).write_text(json.dumps(old))
    new_manifest = json.dumps({"generator": "lieavg 0.1.0", "files": {"a.c": _sha(b"x")}})
    write_outputs({"a.c": b"x", MANIFEST: new_manifest.encode()}, out)
    assert outside.read_bytes() == b"precious" and linked.read_bytes() == b"also precious"
    assert (out / "link.txt").is_symlink() and (out / "edited.c").exists()
    assert not (out / "ours_stale.c").exists()  # the one file provably the earlier run's
    assert (out / "a.c").read_bytes() == b"x"
