"""Checks shared by the tests: standalone meshcat recordings."""

import base64
import re


def RecordedAnimation(html: str) -> bytes:
    """The decoded meshcat ``set_animation`` command embedded in a StaticHtml file (or b"")."""
    for payload in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html):
        data = base64.b64decode(payload)
        if b"set_animation" in data:
            return data
    return b""


def assert_standalone_recording(html: str, paths) -> bytes:
    """The file is a standalone page (no remote scripts, all embedded) holding one animation
    that moves every scene path in ``paths`` (bytes or str); returns the animation."""
    assert html.lstrip().lower().startswith("<!doctype html")
    assert len(html) > 1_000_000, "meshcat's scripts must be embedded"
    assert not re.search(r"<script[^>]+src=[\"']https?://", html), "must not load remote scripts"
    animation = RecordedAnimation(html)
    assert animation, "no set_animation command in the file"
    for path in paths:
        name = path.encode() if isinstance(path, str) else path
        assert name in animation, f"{name!r} is not animated"
    assert b".position" in animation and b".quaternion" in animation
    return animation
