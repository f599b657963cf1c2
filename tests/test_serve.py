"""formation_lib.serve: the built book over http on 127.0.0.1 (modules need http)."""

from __future__ import annotations

import threading
import urllib.request

import pytest

from formation_lib import serve


@pytest.fixture
def book(tmp_path):
    (tmp_path / "index.html").write_text("<p>book</p>")
    (tmp_path / "_static").mkdir()
    (tmp_path / "_static" / "m.mjs").write_text("export const a = 1;\n")
    return tmp_path


def test_serves_modules_with_a_javascript_type(book):
    server = serve.make_server(book, port=0)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        base = f"http://127.0.0.1:{server.server_port}/"
        with urllib.request.urlopen(base + "_static/m.mjs", timeout=10) as r:
            assert r.headers["Content-Type"].startswith("text/javascript")
            assert r.read() == b"export const a = 1;\n"
        with urllib.request.urlopen(base, timeout=10) as r:
            assert b"book" in r.read()
    finally:
        server.shutdown()
        server.server_close()


def test_listens_on_loopback_only(book):
    server = serve.make_server(book, port=0)
    try:
        assert server.server_address[0] == "127.0.0.1"
    finally:
        server.server_close()


@pytest.mark.parametrize("port", [-1, 65536, 1.5])
def test_bad_port_is_named(book, port):
    with pytest.raises(ValueError, match="port must be an integer from 0 to 65535"):
        serve.make_server(book, port=port)


def test_missing_build_is_named(tmp_path):
    with pytest.raises(ValueError, match="no built book"):
        serve.make_server(tmp_path / "nothing", port=0)
    assert serve.main([str(tmp_path / "nothing"), "--port", "0"]) == 2


def test_is_a_command():
    assert serve.COMMAND.name == "serve"
