import functools
import http.server
import shutil
import subprocess
import sys
import threading

import pytest

from exoglove.references.fetch import FetchError, fetch, manifest, sha256_of, verify


class QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


@pytest.fixture()
def serve():
    """Serve a folder over HTTP on 127.0.0.1; yields a function folder -> base URL."""
    servers = []

    def start(folder):
        handler = functools.partial(QuietHandler, directory=str(folder))
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        servers.append(server)
        return f"http://127.0.0.1:{server.server_address[1]}/"

    yield start
    for server in servers:
        server.shutdown()


def test_manifest_pins_every_shared_file(shared_data):
    pinned = manifest("dexycb-subject01")
    assert pinned["base_url"].startswith("https://") and "CC BY-NC 4.0" in pinned["licence"]
    assert sorted(pinned["sha256"]) == sorted(p.name for p in shared_data.glob("*.npz"))
    assert verify("dexycb-subject01", shared_data)


def test_fetch_downloads_and_verifies(serve, shared_data, tmp_path):
    paths = fetch("dexycb-subject01", tmp_path / "d", base_url=serve(shared_data), progress=False)
    assert len(paths) == 40
    for path in paths:
        assert sha256_of(path) == sha256_of(shared_data / path.name)


def test_fetch_rejects_a_tampered_file_and_leaves_nothing_half_written(serve, shared_data, tmp_path):
    mirror = tmp_path / "mirror"
    shutil.copytree(shared_data, mirror)
    victim = sorted(mirror.glob("*.npz"))[0]
    victim.chmod(0o644)
    content = bytearray(victim.read_bytes())
    content[100] ^= 0xFF
    victim.write_bytes(bytes(content))
    with pytest.raises(FetchError, match=f"{victim.name}: SHA-256 .* does not match the pinned"):
        fetch("dexycb-subject01", tmp_path / "d", base_url=serve(mirror), progress=False)
    assert not (tmp_path / "d" / victim.name).exists()
    assert not list((tmp_path / "d").glob("*.part"))


def test_fetch_unreachable_and_unknown_dataset(tmp_path):
    with pytest.raises(FetchError, match="downloading http://127.0.0.1:9/.* failed"):
        fetch("dexycb-subject01", tmp_path, base_url="http://127.0.0.1:9/", progress=False, timeout_s=2)
    with pytest.raises(FetchError, match="valid datasets are: dexycb-subject01"):
        manifest("dexycb-subject99")


def test_cli_fetch_prints_the_licence(serve, shared_data, tmp_path):
    out = subprocess.run([sys.executable, "-m", "exoglove.cli", "data", "fetch", "dexycb-subject01",
                          "--out", str(tmp_path), "--base-url", serve(shared_data)],
                         capture_output=True, text=True, check=True).stdout
    assert "CC BY-NC 4.0" in out and "40 files verified" in out
