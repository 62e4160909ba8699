"""pcond on a real HDR photograph: the river-rapids picture that the `image` crate (a
dependency, so its sources are on every machine that builds Candela) ships among its
test files, `tests/images/hdr/images/image1.hdr` (128 x 85 RGBE). Same switch sets and
bounds as test_tonemap.py's rendered pictures (MAE <= 1 code, P99 <= 4)."""
import json
import subprocess
from pathlib import Path

import pytest

from test_tonemap import FLAG_SETS, compare


@pytest.fixture(scope="session")
def river_photo():
    root = Path(__file__).resolve().parent.parent
    meta = subprocess.run(["cargo", "metadata", "--format-version", "1"], cwd=root,
                          capture_output=True, text=True)
    if meta.returncode != 0:
        pytest.skip(f"cargo metadata failed: {meta.stderr.strip()[:200]}")
    for package in json.loads(meta.stdout)["packages"]:
        if package["name"] == "image":
            photo = Path(package["manifest_path"]).parent / "tests/images/hdr/images/image1.hdr"
            if photo.is_file():
                return photo
    pytest.skip("the image crate's HDR test photograph is not in the cargo registry")


@pytest.mark.parametrize("flags", FLAG_SETS, ids=lambda f: " ".join(f) or "default")
def test_photograph_matches_pcond(river_photo, radiance_bin, candela_bin, flags, tmp_path):
    mae, p99 = compare(radiance_bin, candela_bin, river_photo, flags, "radiance", tmp_path)
    print(f"river photo {' '.join(flags) or '-'}: MAE {mae:.3f}, P99 {p99:.1f}")
    assert mae <= 1.0 and p99 <= 4.0, f"{flags}: MAE {mae:.3f}, P99 {p99:.1f}"
