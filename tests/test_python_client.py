"""client/python/haze_client.py against a real haze-server on a free port.
    python3 tests/test_python_client.py HAZE_SERVER_BINARY SOURCE_DIR"""
import os
import socket
import subprocess
import sys
import tempfile
import time
import unittest
import urllib.request

SERVER, SOURCE = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(SOURCE, "client", "python"))
from haze_client import Client, HazeError, volume_id  # noqa: E402

TORUS = os.path.join(SOURCE, "tests", "data", "Autodesk_arnold-usd_torus01.vdb")
SMALL = {"quality": "draft", "output": {"width": 64, "height": 36}}


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, *flags):
        self.dir = tempfile.TemporaryDirectory()
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.process = subprocess.Popen([SERVER, "--port", str(self.port), "--data-dir", self.dir.name, *flags],
                                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(100):
            try:
                urllib.request.urlopen(self.url + "/healthz", timeout=1).read()
                return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError("haze-server did not start")

    def uploads(self):
        """POST /v1/volumes requests the server counted, from /metrics."""
        text = urllib.request.urlopen(self.url + "/metrics", timeout=5).read().decode()
        return sum(int(line.rsplit(" ", 1)[1]) for line in text.splitlines()
                   if line.startswith('haze_requests_total{route="/v1/volumes",') and 'status="20' in line)

    def stop(self):
        self.process.terminate()
        self.process.wait(timeout=30)
        self.dir.cleanup()


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.server = Server()
        cls.haze = Client(cls.server.url)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_health(self):
        health = self.haze.health()
        self.assertEqual(health["status"], "ok")
        self.assertIn(health["egl_platform"], ("surfaceless", "device"))

    def test_upload_is_skipped_when_the_server_has_the_bytes(self):
        with open(TORUS, "rb") as f:
            data = f.read()
        first = self.haze.upload(TORUS)
        self.assertEqual(first["id"], volume_id(TORUS))
        self.assertEqual(first["id"], volume_id(data))
        before = self.server.uploads()
        again = self.haze.upload(data)
        self.assertFalse(again["uploaded"])
        self.assertEqual(again["id"], first["id"])
        self.assertEqual(self.server.uploads(), before, "the second upload sent the bytes again")
        self.assertIn(first["id"], [v["id"] for v in self.haze.volumes()])

    def test_render_png_bytes_and_exr_file(self):
        result = self.haze.render(SMALL, TORUS)
        self.assertEqual(result.image[:8], b"\x89PNG\r\n\x1a\n")
        self.assertEqual(result.content_type, "image/png")
        self.assertIn("camera;dur=", result.server_timing)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "torus.exr")
            exr = self.haze.render_to_file(SMALL, path, volume=volume_id(TORUS))
            with open(path, "rb") as f:
                self.assertEqual(f.read(4), b"\x76\x2f\x31\x01")  # OpenEXR magic
            self.assertEqual(exr.afm_cache, "hit", "same light and volume: the map is reused")

    def test_emission_passes_through_and_keeps_the_map(self):
        """SPEC's emission object reaches the renderer unchanged; it is not part of the map key."""
        fire = os.path.join(SOURCE, "tests", "data", "PixarAnimationStudios_OpenUSD_densityAndHeat.vdb")
        scene = {"medium": {"density_scale": 1.5},
                 "lights": [{"type": "directional", "direction": [0, -1, 0], "intensity": 1}],
                 "quality": "draft", "output": {"width": 48, "height": 48}}
        smoke = self.haze.render(scene, fire)
        scene["emission"] = {"grid": "heat", "mode": "blackbody", "intensity": 1, "temperature_scale": 2600}
        glowing = self.haze.render(scene, fire)
        self.assertEqual(glowing.afm_cache, "hit", "emission settings do not change the light map")
        self.assertNotEqual(glowing.image, smoke.image, "the emission did not reach the image")
        scene["emission"]["temperature_scale"] = 3000
        hotter = self.haze.render(scene, fire)
        self.assertEqual(hotter.afm_cache, "hit")
        self.assertNotEqual(hotter.image, glowing.image)
        scene["emission"]["grid"] = "temperature"
        with self.assertRaises(HazeError) as missing:
            self.haze.render(scene, fire)
        self.assertEqual((missing.exception.status, missing.exception.field), (400, "emission.grid"))

    def test_errors_carry_the_servers_json(self):
        with self.assertRaises(HazeError) as bad:
            self.haze.render({"camera": {"position": [0, 0, 3], "look_at": [0, 0, 0], "fov_y_deg": 500}}, TORUS)
        self.assertEqual(bad.exception.status, 400)
        self.assertEqual(bad.exception.code, "invalid_scene")
        self.assertEqual(bad.exception.field, "camera.fov_y_deg")
        with self.assertRaises(HazeError) as refused:
            self.haze.upload(b"not a vdb file")
        self.assertEqual(refused.exception.status, 415)
        self.assertIsNone(self.haze.volume("0" * 64))
        self.assertFalse(self.haze.delete("0" * 64))
        with self.assertRaises(HazeError) as unreachable:
            Client(f"http://127.0.0.1:{free_port()}", timeout=2).health()
        self.assertEqual(unreachable.exception.status, 0)


class TokenTest(unittest.TestCase):
    def test_token(self):
        server = Server("--token", "s3cret")
        try:
            with self.assertRaises(HazeError) as denied:
                Client(server.url).volumes()
            self.assertEqual((denied.exception.status, denied.exception.code), (401, "unauthorized"))
            self.assertEqual(Client(server.url, token="s3cret").volumes(), [])
        finally:
            server.stop()


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
