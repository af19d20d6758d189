"""Ray-traced channels (`channel=raytraced`) against the physics: free space is ristool's spherical-wave LOS link
element pair by element pair; one reflecting face is the image path with the Fresnel coefficient computed by
hand; each element pair's path through its bounce's image equals that pair traced on its own."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("sionna.rt")

from ristool.channels import raytraced  # noqa: E402
from ristool.channels.draw import draw_channels  # noqa: E402
from ristool.channels.files import load_channels  # noqa: E402
from ristool.cli import app  # noqa: E402
from ristool.config.compose import load_config  # noqa: E402
from ristool.config.schema import TracedArrays  # noqa: E402
from ristool.errors import RistoolError  # noqa: E402
from ristool.physics.constants import SPEED_OF_LIGHT_M_S  # noqa: E402

DATA = Path(__file__).parent / "data"
FREQUENCY_HZ = 0.12e12
WAVELENGTH_M = SPEED_OF_LIGHT_M_S / FREQUENCY_HZ
EPS0 = 8.8541878128e-12
PHASE_RAD, MAGNITUDE = 0.02, 1e-3  # the free-space tolerances: phase within 0.02 rad, magnitude 0.1 %
TRACED = ["channel=raytraced", "channel.cache_dir=null", "precision=complex128"]
NO_CLUTTER = ["scenario.user_clutter_db_per_m=0"]


def agree(traced: np.ndarray, expected: np.ndarray) -> tuple[float, float]:
    """The largest phase error (rad) and relative magnitude error of `traced` against `expected`, entry by entry."""
    ratio = traced / expected
    return float(np.abs(np.angle(ratio)).max()), float(np.abs(np.abs(ratio) - 1).max())


def links(channel_set) -> dict[str, np.ndarray]:
    named = {"W": channel_set.W, **{f"H{i}": h for i, h in enumerate(channel_set.H, 1)}}
    named.update({f"G{i}": g for i, g in enumerate(channel_set.G, 1) if g is not None})
    return named


@pytest.mark.parametrize(
    ("arrays", "sizes"),
    [
        ("image", ["system=fig3"]),  # M = 8, N = 64, K = 4: the two-hop chain
        ("elements", ["system=fig3", "antennas=2", "elements=4", "users=2"]),  # every pair traced: kept small
    ],
)
def test_free_space_is_the_spherical_los_link_on_every_link_of_a_two_hop_chain(arrays, sizes):
    setting = [*sizes, "hop=2", "distance=10", "profile.realizations=2", *NO_CLUTTER]
    traced = draw_channels(
        load_config([*setting, *TRACED, "channel.scene=empty", f"channel.arrays={arrays}", "channel.origin_m=[3,-2,1]"])
    )
    spherical = draw_channels(
        load_config([*setting, "channel=los", "channel.k_factor_db=null", "channel.wavefront=spherical"])
    )
    expected = links(spherical)
    assert set(links(traced)) == set(expected) == {"W", "H1", "H2", "G2"}
    for name, h in links(traced).items():
        phase, magnitude = agree(h, expected[name].astype(np.complex128))
        assert phase < PHASE_RAD and magnitude < MAGNITUDE, (name, phase, magnitude)
    assert np.array_equal(traced.extras["user_positions_m"], spherical.extras["user_positions_m"])


def fresnel_tm(eps_r: float, sigma_s_m: float, cos_theta: float) -> complex:
    """The TM (parallel) reflection coefficient of a half-space: (eta cos - sqrt(eta - sin^2)) / (eta cos + ...),
    eta = eps_r - j sigma / (eps0 omega), theta from the normal."""
    eta = eps_r - 1j * sigma_s_m / (EPS0 * 2 * math.pi * FREQUENCY_HZ)
    root = np.sqrt(eta - (1 - cos_theta**2))
    return complex((eta * cos_theta - root) / (eta * cos_theta + root))


def spreading(distance_m: np.ndarray) -> np.ndarray:
    """Free space's power gain (lambda / (4 pi d))^2 of isotropic elements, and nothing else."""
    return (WAVELENGTH_M / (4 * math.pi * distance_m)) ** 2


def plane_config():
    return load_config([*TRACED, f"channel.scene={DATA / 'ground_plane.xml'}", "channel.max_depth=1"]).channel


def test_one_reflecting_face_is_the_image_path_with_the_fresnel_coefficient_by_hand():
    """A vertical element 2 m above a 1 m-thick face (eps_r 5.24, 0.46 S/m) to one 1.5 m above it, 5 m away: the
    LOS ray and the image path, lambda / (4 pi d) exp(-j 2 pi d / lambda), the latter times the TM coefficient at
    its angle of incidence (the field of a vertical element lies in the plane of incidence)."""
    cfg = plane_config()
    scene, used = raytraced.load_scene(cfg, FREQUENCY_HZ)
    assert used == {"ground-mat": (pytest.approx(5.24), pytest.approx(0.46), pytest.approx(1.0))}
    source, target = np.array([0.0, 0.0, 2.0]), np.array([5.0, 0.0, 1.5])
    traced = raytraced.trace(scene, source[None], target[None], cfg, seed=1)
    found = traced.gamma[0, 0] != 0
    assert found.sum() == 2
    kinds = traced.kinds[0, 0, found, 0]
    reflected = int(np.flatnonzero(found)[kinds == raytraced.SPECULAR][0])
    image_m = math.hypot(5.0, 2.0 + 1.5)
    assert traced.length_m[0, 0, reflected] == pytest.approx(image_m, abs=1e-6)
    gamma = fresnel_tm(5.24, 0.46, (2.0 + 1.5) / image_m)
    phase, magnitude = agree(np.array([traced.gamma[0, 0, reflected]]), np.array([gamma]))
    assert phase < PHASE_RAD and magnitude < MAGNITUDE
    h = raytraced.link_matrix(traced, 0, source[None], target[None], spreading, WAVELENGTH_M, cfg.arrays)
    los_m = math.hypot(5.0, 0.5)
    by_hand = sum(
        g * WAVELENGTH_M / (4 * math.pi * d) * np.exp(-2j * math.pi * d / WAVELENGTH_M)
        for g, d in ((1.0, los_m), (gamma, image_m))
    )
    phase, magnitude = agree(h, np.array([[by_hand]]))
    assert phase < PHASE_RAD and magnitude < MAGNITUDE


def test_each_element_pairs_path_through_the_image_is_that_pair_traced_on_its_own():
    """Over the reflecting face, 4 x 4 elements 2 lambda apart (the paper's RIS spacing) to 2 x 2 of lambda / 2,
    1.5 m away: the image form of one centre trace equals every pair traced as its own devices (`arrays=elements`)
    in phase, and in magnitude to 1 % (it keeps the centre path's Fresnel coefficient, at its angle of incidence,
    for every pair: 0.3 % here), while the far-field plane form misses the aperture's phase curvature."""
    cfg = plane_config()
    scene, _ = raytraced.load_scene(cfg, FREQUENCY_HZ)
    half, spaced = WAVELENGTH_M / 2, 2 * WAVELENGTH_M
    grid = np.array([[0.0, (i - 1.5) * spaced, (j - 1.5) * spaced] for i in range(4) for j in range(4)])
    small = np.array([[(i - 0.5) * half, 0.0, (j - 0.5) * half] for i in range(2) for j in range(2)])
    tx_centre, rx_centre = np.array([0.0, 0.0, 0.6]), np.array([1.5, 0.3, 0.4])
    tx, rx = tx_centre + grid, rx_centre + small
    centre = raytraced.trace(scene, tx_centre[None], rx_centre[None], cfg, seed=1)
    image = raytraced.link_matrix(centre, 0, tx, rx, spreading, WAVELENGTH_M, TracedArrays.image)
    plane = raytraced.link_matrix(centre, 0, tx, rx, spreading, WAVELENGTH_M, TracedArrays.plane)
    pairs = raytraced.trace(scene, tx, rx, cfg, seed=1)
    each = raytraced.element_matrix(pairs, slice(None), slice(None), spreading, WAVELENGTH_M)
    assert (pairs.gamma != 0).sum(axis=-1).min() == 2  # every pair has its LOS ray and its reflection
    phase, magnitude = agree(image, each)
    assert phase < PHASE_RAD and magnitude < 0.01
    assert agree(plane, each)[0] > PHASE_RAD


def test_p2040_laws_give_the_scene_material_at_the_carrier_and_a_key_overrides_them():
    eps_r, sigma, span = raytraced.carrier_material("concrete", FREQUENCY_HZ)
    assert (eps_r, span) == (5.24, (1.0, 100.0)) and sigma == pytest.approx(0.0462 * 120**0.7822)
    glass = raytraced.carrier_material("glass", FREQUENCY_HZ)
    assert glass[2] == (0.1, 100.0)  # 100 GHz lies nearer than 220 GHz in log frequency
    assert raytraced.carrier_material("glass", 300e9)[:2] == (5.79, pytest.approx(0.0004 * 300**1.658))
    concrete = [*TRACED, f"channel.scene={DATA / 'concrete_floor.xml'}"]
    _, used = raytraced.load_scene(load_config(concrete).channel, FREQUENCY_HZ)
    assert list(used.values()) == [(5.24, pytest.approx(sigma), pytest.approx(1.0))]
    given = load_config([*concrete, "+channel.materials.concrete=[6.5,2.0]"]).channel
    _, used = raytraced.load_scene(given, FREQUENCY_HZ)
    assert list(used.values()) == [(6.5, 2.0, pytest.approx(1.0))]


@pytest.mark.parametrize(
    "override",
    [
        "channel.materials.concrete=[6,2]",  # the documented form, ints where floats are asked
        "channel.materials={concrete: [6, 2.0]}",  # the dict form
        "+channel.materials.itu_concrete=[6.0,2]",  # by the scene's material name, with a +
    ],
)
def test_a_material_is_given_by_its_key_as_documented(override):
    given = load_config([*TRACED, f"channel.scene={DATA / 'concrete_floor.xml'}", override]).channel
    assert list(given.materials.values()) == [[6.0, 2.0]]
    assert all(isinstance(v, float) for v in next(iter(given.materials.values())))
    _, used = raytraced.load_scene(given, FREQUENCY_HZ)
    assert list(used.values()) == [(6.0, 2.0, pytest.approx(1.0))]


def test_the_materials_table_says_which_laws_are_extrapolated_at_the_carrier():
    from ristool.bench.raytrace import materials

    at_carrier = materials(FREQUENCY_HZ).set_index("material")
    assert (at_carrier["at the carrier"] == "extrapolated").all()
    assert at_carrier.loc["concrete", "conductivity (S/m)"] == f"{0.0462 * 120**0.7822:.3g}"
    assert materials(50e9).set_index("material").loc["concrete", "at the carrier"] == "within its range"


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("channel.scene=no_such_scene", "channel.scene: 'no_such_scene' is neither 'empty'"),
        ("+channel.materials.concrete=[0.5,1.0]", "channel.materials.concrete: expected [relative permittivity >= 1"),
        ("channel.origin_m=[1,2]", "channel.origin_m: expected [x, y, z] in metres"),
    ],
)
def test_bad_traced_keys_are_refused_in_one_line_naming_the_key(tmp_path, override, named):
    scene = [] if "scene" in override else [f"channel.scene={DATA / 'concrete_floor.xml'}"]
    out = tmp_path / "x"
    args = ["generate", *TRACED, *scene, override, "profile.realizations=1", f"output_dir={out}"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and len(result.output.strip().splitlines()) == 1, result.output
    assert named in result.output and "Traceback" not in result.output
    assert not out.exists()


@pytest.mark.parametrize(
    ("xml", "reason"),
    [
        ('<scene version="2.1.0">\n    <shape type="rectangle"\n', "not well-formed XML (unclosed token: line 2"),
        ('<scene>\n    <shape type="rectangle" id="floor"/>\n</scene>\n', "Missing version attribute"),
    ],
)
def test_a_scene_file_sionna_cannot_load_is_named_in_one_line(tmp_path, xml, reason):
    scene = tmp_path / "scene.xml"
    scene.write_text(xml)
    out = tmp_path / "x"
    args = ["generate", *TRACED, f"channel.scene={scene}", "profile.realizations=1", f"output_dir={out}"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert result.output.startswith(f"error: channel.scene: {scene}: ") and reason in result.output
    assert "expected a Mitsuba XML scene" in result.output and not out.exists()


@pytest.mark.parametrize(
    ("scene", "override", "key", "named"),
    [
        ("concrete_floor.xml", "channel.materials.glass=[5,1]", "glass", "its materials: itu_concrete (ITU concrete)"),
        ("empty", "channel.materials={concrete: [5, 1]}", "concrete", "it holds no object"),
    ],
)
def test_a_material_the_scene_does_not_have_is_refused_before_the_trace(
    tmp_path, monkeypatch, scene, override, key, named
):
    def no_trace(*args, **kwargs):
        raise AssertionError("traced before the materials were checked")

    monkeypatch.setattr(raytraced, "trace", no_trace)
    where = scene if scene == "empty" else DATA / scene
    out = tmp_path / "x"
    args = ["generate", *TRACED, f"channel.scene={where}", override, "profile.realizations=1", f"output_dir={out}"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1, result.output
    assert result.output.startswith(f"error: channel.materials.{key}: scene {where} has no material or ITU material")
    assert named in result.output and not out.exists()


def test_a_trace_shows_its_progress_by_node_and_changes_no_number(monkeypatch):
    """On a terminal (here forced, to a buffer) the trace counts its transmitting nodes, the BS and each RIS; off
    one (the tests) the bar is off (`disable=None`); the channels are the same bit for bit."""
    import io

    setting = ["hop=2", "antennas=2", "users=2", "elements=4", "profile.realizations=1", *TRACED]
    cfg = load_config([*setting, "channel.scene=empty"])
    quiet = draw_channels(cfg)
    shown, asked, bars = io.StringIO(), [], []

    def bar(*args, **kwargs):
        asked.append(kwargs.get("disable", "unset"))
        bars.append(raytraced_tqdm(*args, **{**kwargs, "disable": False, "file": shown, "mininterval": 0}))
        return bars[-1]

    raytraced_tqdm = raytraced.tqdm
    monkeypatch.setattr(raytraced, "tqdm", bar)
    loud = draw_channels(cfg)
    assert asked == [None] and [(b.n, b.total, b.unit) for b in bars] == [(3, 3, "node")]
    assert "trace: 100%" in shown.getvalue() and "3/3" in shown.getvalue()
    assert np.array_equal(loud.W, quiet.W) and all(np.array_equal(a, b) for a, b in zip(loud.H, quiet.H, strict=True))


def test_without_sionna_rt_the_traced_model_names_the_extra_to_install(monkeypatch):
    def missing(name: str) -> str:
        raise raytraced.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(raytraced.metadata, "version", missing)
    with pytest.raises(RistoolError, match=r"pip install 'ristool\[rt\]'"):
        raytraced.sionna_rt()
    monkeypatch.setattr(raytraced.metadata, "version", lambda name: "2.2.0")
    with pytest.raises(RistoolError, match="sionna-rt 2.2.0 is installed; its LLVM back end needs a newer LLVM"):
        raytraced.sionna_rt()


def test_a_traced_draw_is_kept_keyed_and_read_back_and_a_draw_alone_is_the_same_in_a_batch(tmp_path):
    """The street canyon, one hop: realization 1 of a draw of 2 is the draw of it alone (its users from its own
    stream, its links from its own paths); the draw is kept in the cache folder and read from there (the same
    numbers, no second file); another seed is another file."""
    setting = ["system=fig3", "hop=1", "distance=8", "channel=raytraced", f"channel.cache_dir={tmp_path}"]
    two = draw_channels(load_config([*setting, "profile.realizations=2"]))
    alone = draw_channels(load_config([*setting, "profile.realizations=1"]), first=1)
    assert np.array_equal(two.W[1], alone.W[0]) and np.array_equal(two.G[0][1], alone.G[0][0])  # bit for bit
    assert len(list(tmp_path.glob("*.npz"))) == 2
    again = draw_channels(load_config([*setting, "profile.realizations=2"]))
    assert np.array_equal(again.W, two.W) and len(list(tmp_path.glob("*.npz"))) == 2
    kept = load_channels(
        next(p for p in tmp_path.glob("simple_street_canyon_*.npz") if load_channels(p).W.shape[0] == 2)
    )
    assert np.allclose(kept.W, two.W, rtol=1e-6)
    draw_channels(load_config([*setting, "profile.realizations=2", "seed=3"]))
    assert len(list(tmp_path.glob("*.npz"))) == 3
    assert np.abs(two.G[0]).max() > 0 and np.isfinite(two.W).all()


def test_generate_writes_a_traced_channel_file_that_evaluate_runs_on(tmp_path):
    folder = tmp_path / "generated"
    args = ["generate", "system=fig3", "hop=1", "distance=8", "channel=raytraced", f"channel.cache_dir={tmp_path}"]
    result = CliRunner().invoke(app, [*args, "profile.realizations=2", f"output_dir={folder}"])
    assert result.exit_code == 0, result.output
    files = list(folder.rglob("channels.npz"))
    assert len(files) == 1
    run = tmp_path / "run"
    evaluate = ["evaluate", "method=manifold", f"channel_file={files[0]}", f"output_dir={run}"]
    result = CliRunner().invoke(app, evaluate)
    assert result.exit_code == 0, result.output
    assert (run / "metrics.csv").is_file()
