"""``eorinfer sky download`` against a loopback HTTP server (tests never reach the network)."""

from __future__ import annotations

import functools
import http.server
import json
import threading

import pytest

from eorinfer.cli import main
from eorinfer.errors import InputError
from eorinfer.sky.download import default_cache_dir, download_map, sha256_file

HASLAM64_SHA256 = "8310e496a3f46f2776df50459403c0a2ef57e8c10b2b4d52c82c529caca3d797"


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):  # keep test output clean
        pass


@pytest.fixture
def server(haslam_path):
    handler = functools.partial(_QuietHandler, directory=str(haslam_path.parent))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    try:
        yield httpd, f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


def test_download_verifies_and_caches(server, tmp_path, haslam_path):
    httpd, base = server
    url = f"{base}/haslam408_nside64.fits"
    cache = tmp_path / "cache"
    path, cached = download_map(url, sha256=HASLAM64_SHA256, cache_dir=cache)
    assert not cached and path == cache / "haslam408_nside64.fits"
    assert path.read_bytes() == haslam_path.read_bytes()
    assert sha256_file(path) == HASLAM64_SHA256
    assert (cache / "haslam408_nside64.fits.sha256").read_text().startswith(HASLAM64_SHA256)
    httpd.shutdown()  # a second call must not need the server
    path2, cached2 = download_map(url, sha256=HASLAM64_SHA256, cache_dir=cache)
    assert cached2 and path2 == path


def test_wrong_checksum_leaves_nothing(server, tmp_path):
    _, base = server
    cache = tmp_path / "cache"
    with pytest.raises(InputError, match="checksum mismatch"):
        download_map(f"{base}/haslam408_nside64.fits", sha256="0" * 64, cache_dir=cache)
    assert list(cache.iterdir()) == []


def test_missing_remote_file_is_a_clear_error(server, tmp_path):
    _, base = server
    with pytest.raises(InputError, match="download of .* failed"):
        download_map(f"{base}/absent.fits", cache_dir=tmp_path / "c")
    assert list((tmp_path / "c").iterdir()) == []


def test_cli_download_json(server, tmp_path, capsys):
    _, base = server
    argv = ["sky", "download", "--url", f"{base}/haslam408_nside64.fits", "--sha256",
            HASLAM64_SHA256, "--cache", str(tmp_path), "--json"]
    assert main(argv) == 0
    first = json.loads(capsys.readouterr().out)
    assert first["sha256"] == HASLAM64_SHA256 and not first["from_cache"]
    assert main(argv) == 0
    assert json.loads(capsys.readouterr().out)["from_cache"]
    assert main(argv[:5] + ["abc", "--cache", str(tmp_path)]) == 2  # malformed checksum


def test_cache_dir_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("EORINFER_CACHE", str(tmp_path / "e"))
    assert default_cache_dir() == tmp_path / "e"
    monkeypatch.delenv("EORINFER_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "x"))
    assert default_cache_dir() == tmp_path / "x" / "eorinfer"


def test_a_page_that_is_not_healpix_never_enters_the_cache(tmp_path):
    (tmp_path / "srv").mkdir()
    (tmp_path / "srv" / "map.fits").write_text("<html>404 - not found</html>\n")
    handler = functools.partial(_QuietHandler, directory=str(tmp_path / "srv"))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    try:
        url = f"http://127.0.0.1:{httpd.server_address[1]}/map.fits"
        with pytest.raises(InputError, match="did not give a readable HEALPix FITS map"):
            download_map(url, cache_dir=tmp_path / "cache")
    finally:
        httpd.shutdown()
        httpd.server_close()
    assert list((tmp_path / "cache").iterdir()) == []


def test_file_urls_only_when_asked(tmp_path, haslam_path):
    from eorinfer.errors import ConfigError

    url = haslam_path.resolve().as_uri()
    with pytest.raises(ConfigError, match="--allow-file-url"):
        download_map(url, cache_dir=tmp_path)
    path, cached = download_map(url, cache_dir=tmp_path, allow_file=True,
                                sha256=HASLAM64_SHA256)
    assert not cached and path.parent == tmp_path


@pytest.mark.parametrize("url", ["http://host/sub/..", "http://host/", "https://host/.x",
                                 "http://host/a/%2e%2e"])
def test_the_cached_name_stays_inside_the_cache(url, tmp_path):
    from eorinfer.errors import ConfigError

    with pytest.raises(ConfigError, match="plain file name"):
        download_map(url, cache_dir=tmp_path / "c")
    assert not (tmp_path / "c").exists()
