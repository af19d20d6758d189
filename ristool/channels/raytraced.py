r"""Ray-traced channels (`channel=raytraced`): every link of the chain traced by Sionna RT in a scene.

Placement. ristool's geometry (`draw.system_nodes`: the BS at the origin with its ULA along y, the chain's RISs,
the users at `distance` along +x, drawn per realization from the same streams as the stochastic models, so that
both stand on the same placements) is moved into the scene's coordinates, p_scene = o + R_z(heading) p, with
o = `origin_m` and heading = `heading_deg`; `ristool sweep distance=...` moves the users' region (and the last RIS
beside it) along the heading.

Tracing (`trace`). One Sionna RT trace per transmitting node (the BS, each RIS) to every node it reaches (the
next RIS of the chain, the users of every realization), with one isotropic, vertically polarised element at each
node's centre: up to `max_depth` specular reflections, and diffractions and refractions where asked. Path p of a
link gives its interaction points v_1..v_D and its coefficient a_p = Gamma_p lambda / (4 pi L_p), with L_p its
length and Gamma_p what its interactions and the polarisation do to it (1 for the LOS ray; for one reflection the
material's Fresnel coefficient, TM for the vertical polarisation over a horizontal face).

Element pairs (`link_matrix`). H_nm = sum_p Gamma_p sqrt(beta(A_p,nm)) exp(-j 2 pi L_p,nm / lambda), with beta the
link gain of `physics.link_budget.link_gain` (the nodes' antenna or RIS-element gains, the molecular absorption
and, with `scenario_losses`, the scenario's clutter and direct blockage: ristool's element model, applied once)
and, by `arrays`:

    image    : A = L = |T_p(c_t + p_t,m) - (c_r + p_r,n)|, T_p the reflections across the planes of the path's
               specular bounces, in order (each plane through v_i, its normal along u_in - u_out): exact for plane
               faces, and the LOS ray is ristool's spherical wave (`wavefront=spherical`). A path with a bounce of
               another kind (diffraction, refraction) keeps its points: L = |v_1 - x_t,m| + ... + |x_r,n - v_D|,
               right to first order in the aperture;
    plane    : A = L_p, L = L_p - p_t,m . u_dep + p_r,n . u_arr: a plane wave per path from its departure and
               arrival directions (`draw._plane_wave`'s form);
    elements : every element its own device and every element pair traced: its own paths, coefficients and
               lengths (the reference, N_t N_r pairs a link).

Lengths are computed in float64 from the interaction points (Sionna's delays are float32, 0.5 um at 5 m).

Materials (`carrier_material`). Each ITU material of the scene is replaced by a slab of the same thickness whose
permittivity and conductivity follow ITU-R P.2040's laws eps_r = a f^b, sigma = c f^d (f in GHz) at the carrier,
from the frequency range nearest to it (in log frequency): extrapolated beyond P.2040's 100 GHz, docs/model.md
"Ray-traced scenes"; `materials` overrides them per type or material name (a name the scene lacks is refused).
"""

from __future__ import annotations

import hashlib
import importlib
import json
import math
import re
import xml.etree.ElementTree as ElementTree
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from ristool.channels.channel_set import ChannelSet
from ristool.channels.files import load_channels, save_channels
from ristool.channels.nodes import (
    Node,
    Propagation,
    SystemDraw,
    SystemNodes,
    channel_set_of,
    draw_extras,
    draw_rng,
    propagation_of,
    system_nodes,
)
from ristool.config.schema import RaytracedConfig, RootConfig, TracedArrays
from ristool.errors import RistoolError
from ristool.io_atomic import check_writable_dir
from ristool.physics.link_budget import link_gain, wavelength_m

SIONNA_RT = "1.2.2"
"""The Sionna RT release this module is written and checked against (`pip install 'ristool[rt]'`)."""
TRACE_VERSION = 1
"""The traced links' form; a cached draw of another form is traced again."""
VARIANT = "llvm_ad_mono_polarized"  # Mitsuba's CPU variant, the same numbers on every machine
TRACE_THREADS = 1
"""Dr.Jit's threads for a trace: on more, the threads refine a bounce point in an order that changes its last
float32 bits from run to run (1e-9 m in a path's length, 1e-5 in its coefficient: a channel not the same twice);
on one, a seed traces the same channel bit for bit."""
SPECULAR = 1  # Sionna RT's interaction codes: specular reflection (the others: 2 diffuse, 4 refraction, 8 diffraction)
CENTRE_SPACING = 0.5  # the one element's spacing (wavelengths) of a node's array: unused, Sionna asks for one


def sionna_rt() -> Any:
    """`sionna.rt` on Mitsuba's CPU variant, tracing on `TRACE_THREADS`, or a one-line `RistoolError`: not
    installed, a release other than 1.x (2.x's LLVM back end needs a newer LLVM than many machines have, and
    aborts the process on its first trace), or an LLVM back end that cannot start."""
    try:
        version = metadata.version("sionna-rt")
    except metadata.PackageNotFoundError:
        raise RistoolError(
            f"channel=raytraced needs Sionna RT {SIONNA_RT}: pip install 'ristool[rt]' (sionna-rt=={SIONNA_RT})"
        ) from None
    if not version.startswith("1."):
        raise RistoolError(
            f"channel=raytraced: sionna-rt {version} is installed; its LLVM back end needs a newer LLVM than "
            f"15 and aborts on the first trace: pip install sionna-rt=={SIONNA_RT}"
        )
    try:  # imported by name: Dr.Jit's and Mitsuba's stubs do not parse under mypy
        mi = importlib.import_module("mitsuba")
        if mi.variant() is None:
            mi.set_variant(VARIANT)
        rt = importlib.import_module("sionna.rt")
        importlib.import_module("drjit").set_thread_count(TRACE_THREADS)
    except (ImportError, AttributeError) as error:
        reason = " ".join(str(error).split())
        raise RistoolError(
            f"channel=raytraced: Sionna RT {version} cannot start its LLVM back end ({reason}); install "
            "libLLVM (15 or newer) or name it in DRJIT_LIBLLVM_PATH"
        ) from None
    return rt


# --- materials -------------------------------------------------------------------------------------------------


def carrier_material(itu_type: str, frequency_hz: float) -> tuple[float, float, tuple[float, float]]:
    """(eps_r, sigma in S/m, the (low, high) GHz range whose law gave them) of ITU-R P.2040 material `itu_type`
    at `frequency_hz`: eps_r = a f^b, sigma = c f^d (f in GHz) from the range nearest to the carrier in log
    frequency (P.2040's table as Sionna RT ships it; its own range where the carrier lies in one)."""
    table = importlib.import_module("sionna.rt.radio_materials.itu").ITU_MATERIALS_PROPERTIES
    if itu_type not in table:
        known = ", ".join(sorted(table))
        raise RistoolError(f"channel.materials: no ITU material {itu_type!r} (known: {known})")
    f_ghz = frequency_hz / 1e9

    def distance(span: tuple[float, float]) -> float:
        return max(math.log(f_ghz / span[1]), math.log(span[0] / f_ghz), 0.0)

    span, (a, b, c, d) = min(table[itu_type].items(), key=lambda item: distance(item[0]))
    return a * f_ghz**b, c * f_ghz**d, span


def material_override(cfg: RaytracedConfig, *names: str) -> tuple[float, float] | None:
    """`channel.materials`' [eps_r, sigma] for the first of `names` it holds, checked; None where it holds none."""
    for name in names:
        if name in cfg.materials:
            value = list(cfg.materials[name])
            if len(value) != 2 or not (value[0] >= 1 and value[1] >= 0):
                raise RistoolError(
                    f"channel.materials.{name}: expected [relative permittivity >= 1, conductivity >= 0 S/m], "
                    f"got {value}"
                )
            return float(value[0]), float(value[1])
    return None


EMPTY = "empty"  # the scene of free space: no object, the LOS ray alone


def scalar(value: Any) -> float:
    """A Dr.Jit scalar (a material's property) as a float."""
    return float(np.asarray(value).reshape(-1)[0])


def scene_path(rt: Any, scene: str) -> str | None:
    """The XML file of `scene`: a scene bundled with Sionna RT by name, or a Mitsuba XML file by path; None for
    `EMPTY`."""
    if scene == EMPTY:
        return None
    bundled = getattr(rt.scene, scene, None)
    if isinstance(bundled, str) and not scene.startswith("_"):
        return bundled
    if Path(scene).is_file():
        return str(Path(scene).resolve())
    names = sorted(n for n in dir(rt.scene) if not n.startswith("_") and isinstance(getattr(rt.scene, n), str))
    names = [n for n in names if str(getattr(rt.scene, n)).endswith(".xml")]
    raise RistoolError(
        f"channel.scene: {scene!r} is neither {EMPTY!r}, a scene bundled with Sionna RT ({', '.join(names)}) "
        "nor a Mitsuba XML file"
    )


def read_scene(rt: Any, path: str) -> Any:
    """The scene of the XML file at `path` (`rt.load_scene`), or a one-line `RistoolError` naming `channel.scene`
    and the file: XML that does not parse, or a file Mitsuba's parser refuses (no version attribute, an unknown
    plugin, a mesh it cannot find)."""
    try:
        return rt.load_scene(path, merge_shapes=False)
    except ElementTree.ParseError as error:
        reason = f"not well-formed XML ({error})"
    except (RuntimeError, ValueError, AttributeError, TypeError, OSError) as error:  # Mitsuba's parser, Sionna's
        reason = re.sub(r"^\[[\w.]+:\d+\]\s*", "", " ".join(str(error).split())) or type(error).__name__
        reason = f"not a scene Sionna RT can load ({reason})"
    raise RistoolError(f"channel.scene: {path}: {reason}; expected a Mitsuba XML scene (<scene version=...>)")


def check_material_names(cfg: RaytracedConfig, scene: Any) -> None:
    """Refuse a name of `channel.materials` that is neither a material of the scene nor the ITU type of one (it
    would be ignored), naming the scene's materials."""
    materials = {
        obj.radio_material.name: getattr(obj.radio_material, "itu_type", None) for obj in scene.objects.values()
    }
    names = set(materials) | {t for t in materials.values() if t}
    unknown = [name for name in cfg.materials if name not in names]
    if unknown:
        has = ", ".join(f"{n} (ITU {t})" if t else n for n, t in sorted(materials.items()))
        raise RistoolError(
            f"channel.materials.{unknown[0]}: scene {cfg.scene} has no material or ITU material type of that name "
            f"({f'its materials: {has}' if has else 'it holds no object'})"
        )


def load_scene(cfg: RaytracedConfig, frequency_hz: float) -> tuple[Any, dict[str, tuple[float, float, float]]]:
    """The scene of `cfg` at the carrier, every object's material a slab of (eps_r, sigma) at `frequency_hz`
    (`carrier_material`, or `cfg.materials`), one isotropic V-polarised element per device; and the materials
    used, {name: (eps_r, sigma S/m, thickness m)}."""
    rt = sionna_rt()
    path = scene_path(rt, cfg.scene)
    scene = rt.load_scene() if path is None else read_scene(rt, path)
    check_material_names(cfg, scene)
    replaced: dict[str, Any] = {}
    used: dict[str, tuple[float, float, float]] = {}
    for obj in scene.objects.values():
        material = obj.radio_material
        if material.name not in replaced:
            itu_type = getattr(material, "itu_type", None)
            given = material_override(cfg, *(n for n in (material.name, itu_type) if n))
            if given is None:  # a material of the scene's own is kept; an ITU one takes its law at the carrier
                own = (scalar(material.relative_permittivity), scalar(material.conductivity))
                given = own if itu_type is None else carrier_material(itu_type, frequency_hz)[:2]
            eps_r, sigma = given
            thickness = scalar(material.thickness)
            replaced[material.name] = rt.RadioMaterial(
                f"{material.name}-carrier", thickness=thickness, relative_permittivity=eps_r, conductivity=sigma
            )
            used[material.name] = (eps_r, sigma, thickness)
        obj.radio_material = replaced[material.name]
    for name, material in list(scene.radio_materials.items()):
        if isinstance(material, rt.ITURadioMaterial) or not material.is_used:
            scene.remove(name)
    scene.frequency = frequency_hz
    element = {"vertical_spacing": CENTRE_SPACING, "horizontal_spacing": CENTRE_SPACING, "pattern": "iso"}
    scene.tx_array = rt.PlanarArray(num_rows=1, num_cols=1, polarization="V", **element)
    scene.rx_array = rt.PlanarArray(num_rows=1, num_cols=1, polarization="V", **element)
    return scene, used


# --- tracing -----------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Traced:
    """The paths from each of S sources to each of T targets (scene coordinates, m): coefficients Gamma [T, S, P]
    (0 where no path), interaction points [T, S, P, D, 3] and kinds [T, S, P, D] (0 after the last), and the
    lengths L [T, S, P] (float64, from the points)."""

    sources_m: np.ndarray
    targets_m: np.ndarray
    gamma: np.ndarray
    vertices_m: np.ndarray
    kinds: np.ndarray
    length_m: np.ndarray


def trace(scene: Any, sources_m: np.ndarray, targets_m: np.ndarray, cfg: RaytracedConfig, seed: int) -> Traced:
    """Every path (`Traced`) from each of `sources_m` [S, 3] to each of `targets_m` [T, 3], one trace."""
    rt = sionna_rt()
    for name in list(scene.transmitters) + list(scene.receivers):
        scene.remove(name)
    for s, point in enumerate(np.asarray(sources_m, float)):
        scene.add(rt.Transmitter(f"tx{s}", position=[float(x) for x in point]))
    for t, point in enumerate(np.asarray(targets_m, float)):
        scene.add(rt.Receiver(f"rx{t}", position=[float(x) for x in point]))
    paths = rt.PathSolver()(
        scene,
        max_depth=cfg.max_depth,
        samples_per_src=cfg.samples_per_source,
        synthetic_array=True,
        los=True,
        specular_reflection=cfg.max_depth > 0,
        diffuse_reflection=False,
        refraction=cfg.refraction,
        diffraction=cfg.diffraction,
        seed=seed % 2**31,
    )
    a = paths.a[0].numpy().astype(float) + 1j * paths.a[1].numpy().astype(float)
    T, S = len(targets_m), len(sources_m)
    a = a.reshape(T, 1, S, 1, -1)[:, 0, :, 0, :]
    valid = paths.valid.numpy().reshape(T, S, -1).astype(bool)
    P, D = a.shape[-1], cfg.max_depth
    kinds = np.zeros((T, S, P, D), dtype=np.int64)
    vertices = np.zeros((T, S, P, D, 3))
    if D and P:
        kinds = np.moveaxis(paths.interactions.numpy().reshape(D, T, S, P), 0, -1).astype(np.int64)
        vertices = np.moveaxis(paths.vertices.numpy().reshape(D, T, S, P, 3), 0, -2).astype(float)
    kinds = np.where(valid[..., None], kinds, 0)
    length = path_lengths(np.asarray(sources_m, float), np.asarray(targets_m, float), vertices, kinds)
    lam = wavelength_m(float(scene.frequency.numpy()[0]))
    gamma = np.where(valid, a * 4 * math.pi * length / lam, 0.0)
    return Traced(np.asarray(sources_m, float), np.asarray(targets_m, float), gamma, vertices, kinds, length)


def path_lengths(sources_m: np.ndarray, targets_m: np.ndarray, vertices_m: np.ndarray, kinds: np.ndarray) -> np.ndarray:
    """L [T, S, P]: source -> v_1 -> ... -> v_D -> target through each path's interaction points (kinds != 0)."""
    T, S, P, D = kinds.shape
    previous = np.broadcast_to(sources_m[None, :, None, :], (T, S, P, 3))
    length = np.zeros((T, S, P))
    for i in range(D):
        here = kinds[..., i] != 0
        point = np.where(here[..., None], vertices_m[..., i, :], previous)
        length += np.linalg.norm(point - previous, axis=-1)
        previous = point
    return length + np.linalg.norm(targets_m[:, None, None, :] - previous, axis=-1)


def image_map(
    start_m: np.ndarray, vertices_m: np.ndarray, kinds: np.ndarray, end_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """(A [3, 3], b [3]): x -> A x + b, the reflections across the planes of one path's specular bounces, in
    order (the plane of bounce i through v_i with normal u_in - u_out); None where the path has a bounce of
    another kind. `start_m`, `end_m` [3]: its ends; `vertices_m` [D, 3], `kinds` [D]."""
    points = [start_m, *(v for v, k in zip(vertices_m, kinds, strict=True) if k != 0), end_m]
    A, b = np.eye(3), np.zeros(3)
    for i, kind in enumerate(k for k in kinds if k != 0):
        if kind != SPECULAR:
            return None
        u_in = points[i + 1] - points[i]
        u_out = points[i + 2] - points[i + 1]
        normal = u_in / np.linalg.norm(u_in) - u_out / np.linalg.norm(u_out)
        normal /= np.linalg.norm(normal)
        mirror = np.eye(3) - 2 * np.outer(normal, normal)
        A, b = mirror @ A, mirror @ b + 2 * (points[i + 1] @ normal) * normal
    return A, b


def unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def pair_lengths(
    traced: Traced, t: int, p: int, tx: np.ndarray, rx: np.ndarray, arrays: TracedArrays
) -> tuple[np.ndarray, np.ndarray]:
    """(amplitude length A, phase length L) [N_r, N_t] of path p of target t from the single source, for every
    pair of the transmitting elements at `tx` [N_t, 3] and the receiving ones at `rx` [N_r, 3] (scene
    coordinates), by `arrays` (module docstring: image or plane)."""
    source, target = traced.sources_m[0], traced.targets_m[t]
    vertices, kinds = traced.vertices_m[t, 0, p], traced.kinds[t, 0, p]
    inner = vertices[kinds != 0]
    if arrays == TracedArrays.plane:
        departure = unit((inner[0] if len(inner) else target) - source)
        arrival = unit(target - (inner[-1] if len(inner) else source))
        centre = traced.length_m[t, 0, p]
        phase = centre - (tx - source) @ departure
        length = phase[None, :] + ((rx - target) @ arrival)[:, None]
        return np.full_like(length, centre), length
    mapped = image_map(source, vertices, kinds, target)
    if mapped is not None:
        A, b = mapped
        images = tx @ A.T + b
        length = np.linalg.norm(rx[:, None, :] - images[None, :, :], axis=-1)
        return length, length
    middle = float(np.sum(np.linalg.norm(np.diff(inner, axis=0), axis=-1)))
    first = np.linalg.norm(inner[0] - tx, axis=-1)
    last = np.linalg.norm(rx - inner[-1], axis=-1)
    length = last[:, None] + middle + first[None, :]
    return length, length


Gain = Callable[[np.ndarray], np.ndarray]


def link_matrix(
    traced: Traced, t: int, tx: np.ndarray, rx: np.ndarray, gain: Gain, lam: float, arrays: TracedArrays
) -> np.ndarray:
    """H [N_r, N_t] of target t of a trace from one source (a node's centre), its elements at `tx` [N_t, 3] and
    the target's at `rx` [N_r, 3]: sum_p Gamma_p sqrt(gain(A_p)) exp(-j 2 pi L_p / lambda) (module docstring)."""
    h = np.zeros((rx.shape[0], tx.shape[0]), dtype=np.complex128)
    for p in np.flatnonzero(traced.gamma[t, 0] != 0).tolist():
        amplitude, length = pair_lengths(traced, t, p, tx, rx, arrays)
        h += traced.gamma[t, 0, p] * np.sqrt(gain(amplitude)) * np.exp(-2j * math.pi / lam * length)
    return h


def element_matrix(traced: Traced, targets: slice, sources: slice, gain: Gain, lam: float) -> np.ndarray:
    """H [n, m] of a trace from every element to every element (`arrays=elements`): the targets `targets` and the
    sources `sources` of it, each pair's own paths: sum_p Gamma_p,nm sqrt(gain(L)) exp(-j 2 pi L / lambda)."""
    gamma, length = traced.gamma[targets, sources], traced.length_m[targets, sources]
    terms = np.where(gamma != 0, gamma * np.sqrt(gain(length)) * np.exp(-2j * math.pi / lam * length), 0.0)
    return terms.sum(axis=-1)


# --- the system --------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Placement:
    """ristool's frame in the scene's: p_scene = origin + R p (R the turn about z by the heading)."""

    origin_m: np.ndarray
    rotation: np.ndarray

    def points(self, local_m: np.ndarray) -> np.ndarray:
        return local_m @ self.rotation.T + self.origin_m

    def offsets(self, local_m: np.ndarray) -> np.ndarray:
        return local_m @ self.rotation.T


def placement(cfg: RaytracedConfig) -> Placement:
    """The placement of `cfg`: `origin_m` ([x, y, z], checked) and `heading_deg`."""
    origin = np.asarray(cfg.origin_m, dtype=float)
    if origin.shape != (3,) or not np.isfinite(origin).all():
        raise RistoolError(f"channel.origin_m: expected [x, y, z] in metres, got {list(cfg.origin_m)}")
    turn = math.radians(cfg.heading_deg)
    c, s = math.cos(turn), math.sin(turn)
    return Placement(origin, np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))


@dataclass(frozen=True)
class TracedScene:
    """A scene ready to trace: the Sionna RT scene, the placement, the propagation (carrier, absorption) and the
    config's losses on the users' links and on the direct one (dB/m, dB)."""

    scene: Any
    where: Placement
    propagation: Propagation
    clutter_db_per_m: float
    direct_loss_db: float


def traced_scene(cfg: RootConfig) -> TracedScene:
    """The scene of `cfg` ready to trace (`load_scene`), its placement, absorption and the losses it keeps."""
    s, sc, model = cfg.system, cfg.scenario, cfg.channel
    assert isinstance(model, RaytracedConfig)
    where = placement(model)
    scene, _ = load_scene(model, s.frequency_hz)
    losses = model.scenario_losses
    return TracedScene(
        scene,
        where,
        propagation_of(cfg),
        sc.user_clutter_db_per_m if losses else 0.0,
        sc.direct_blockage_db if losses else 0.0,
    )


def node_gain(ts: TracedScene, tx: Node, rx: Node, to_users: bool, direct: bool) -> Gain:
    """beta(L) of a link from `tx` to `rx` (`link_gain`): their gains, absorption, and on the users' links the
    clutter (and on the direct one the blockage) that `scenario_losses` keeps."""
    clutter = ts.clutter_db_per_m if to_users else 0.0
    extra = ts.direct_loss_db if direct else 0.0
    f, kappa = ts.propagation.frequency_hz, ts.propagation.absorption_per_m
    return lambda d: link_gain(d, f, kappa, tx.gain, rx.gain, clutter, extra)


def from_node(
    ts: TracedScene, cfg: RaytracedConfig, seed: int, tx: Node, nodes: list[tuple[Node, Gain]]
) -> list[np.ndarray]:
    """Every link from `tx` (one node, ristool's frame; its centre the same in every realization) to each node of
    `nodes` (centres [R, L, 3], offsets [N, 3], with its gain): [R, L, N, N_t] each, from one trace."""
    lam = ts.propagation.wavelength_m
    tx_centre = ts.where.points(tx.centres_m[0, 0])
    tx_elements = tx_centre + ts.where.offsets(tx.offsets_m)
    targets = [ts.where.points(node.centres_m.reshape(-1, 3)) for node, _ in nodes]
    if cfg.arrays == TracedArrays.elements:
        receivers = [
            (c[:, None, :] + ts.where.offsets(node.offsets_m)[None]).reshape(-1, 3)
            for c, (node, _) in zip(targets, nodes, strict=True)
        ]
        traced = trace(ts.scene, tx_elements, np.concatenate(receivers), cfg, seed)
        out, start = [], 0
        for (node, gain), points in zip(nodes, receivers, strict=True):
            n = len(points)
            h = element_matrix(traced, slice(start, start + n), slice(None), gain, lam)
            out.append(h.reshape(*node.centres_m.shape[:-1], node.offsets_m.shape[0], tx_elements.shape[0]))
            start += n
        return out
    # a node that stands still over the realizations (a RIS) is traced once
    targets = [c[:1] if len(c) > 1 and np.all(c == c[0]) else c for c in targets]
    traced = trace(ts.scene, tx_centre[None], np.concatenate(targets), cfg, seed)
    out, start = [], 0
    for (node, gain), centres in zip(nodes, targets, strict=True):
        offsets = ts.where.offsets(node.offsets_m)
        links = [
            link_matrix(traced, start + t, tx_elements, c + offsets, gain, lam, cfg.arrays)
            for t, c in enumerate(centres)
        ]
        stacked = np.stack(links)
        shape = (*node.centres_m.shape[:-1], *links[0].shape)
        out.append(np.broadcast_to(stacked, (int(np.prod(shape[:-2])), *shape[-2:])).reshape(shape).copy())
        start += len(centres)
    return out


def traced_links(
    ts: TracedScene, cfg: RootConfig, nodes: SystemNodes, chain: bool = True
) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray | None], dict[str, np.ndarray]]:
    """W [R, K, M], H_i and G_i of the system at `nodes`, traced (`from_node`, one trace per transmitting node),
    and their gains (the mean |entry|^2: gain_W, gain_Hi [R], gain_Gi [R, K]); chain=False: the users' links
    alone (H empty)."""
    model = cfg.channel
    assert isinstance(model, RaytracedConfig)
    users, ris = nodes.users, nodes.ris
    W = np.zeros(0)
    H: list[np.ndarray] = []
    G: list[np.ndarray | None] = []
    transmitters = [nodes.bs, *ris]
    progress = tqdm(transmitters, desc="trace", unit="node", leave=False, disable=None)  # stderr, on a terminal
    for i, tx in enumerate(progress):
        served = np.array([h == i for h in nodes.hops])
        targets: list[tuple[Node, Gain]] = []
        if chain and i < len(ris):
            targets.append((ris[i], node_gain(ts, tx, ris[i], to_users=False, direct=False)))
        if i == 0 or served.any():
            targets.append((users, node_gain(ts, tx, users, to_users=True, direct=i == 0)))
        links = from_node(ts, model, cfg.seed, tx, targets) if targets else []
        if chain and i < len(ris):
            H.append(links.pop(0)[:, 0])
        if i == 0:
            W = links[0][:, :, 0, :]
        else:
            G.append(links[0][:, :, 0, :] * served[None, :, None] if served.any() else None)
    gains = {"gain_W": np.mean(np.abs(W) ** 2, axis=-1)}
    gains.update({f"gain_H{i}": np.mean(np.abs(h) ** 2, axis=(-2, -1)) for i, h in enumerate(H, start=1)})
    gains.update({f"gain_G{i}": np.mean(np.abs(g) ** 2, axis=-1) for i, g in enumerate(G, start=1) if g is not None})
    return W, H, G, gains


def cache_key(cfg: RootConfig, realizations: int, stream: tuple[int, ...], first: int) -> str:
    """What a traced draw depends on, hashed: the channel's keys (but its cache folder), the system's and the
    scenario's, the seed, the realizations drawn, the versions of Sionna RT and of the traced form, and the scene
    file's bytes."""
    from omegaconf import OmegaConf

    model = cfg.channel
    assert isinstance(model, RaytracedConfig)
    channel = {k: v for k, v in asdict(model).items() if k != "cache_dir"}
    system = {k: v for k, v in asdict(cfg.system).items() if k not in ("pt_w", "noise_figure_db", "scheduling")}
    rt = sionna_rt()
    path = scene_path(rt, model.scene)
    scene = b"" if path is None else Path(path).read_bytes()
    words = {
        "channel": channel,
        "system": system,
        "scenario": asdict(cfg.scenario),
        "seed": cfg.seed,
        "draw": [realizations, list(stream), first],
        "versions": [metadata.version("sionna-rt"), TRACE_VERSION],
        "scene": hashlib.sha256(scene).hexdigest(),
    }
    text = json.dumps(OmegaConf.to_container(OmegaConf.create(words)), sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def traced_system(cfg: RootConfig, realizations: int, stream: tuple[int, ...], first: int) -> SystemDraw:
    """`draw.draw_system` on a traced scene: the users drawn as every model draws them, every link traced
    (`traced_links`); an evaluation's draw (no `stream`) kept in `channel.cache_dir` (a channel file, keyed by
    `cache_key`) and read from there when the same draw is asked for again."""
    model = cfg.channel
    assert isinstance(model, RaytracedConfig)
    nodes = system_nodes(cfg, realizations, draw_rng(cfg, realizations, stream, first))
    first = first if not stream else 0
    cached = None
    if model.cache_dir is not None and not stream:  # a training episode's draw is used once: not kept
        stem = Path(model.scene).stem
        cached = Path(model.cache_dir) / f"{stem}_{cache_key(cfg, realizations, stream, first)}.npz"
    if cached is not None and cached.is_file():
        stored = load_channels(cached)
        channel_set = channel_set_of(cfg, stored.W, stored.H, stored.G, stored.extras, first)
    else:
        if cached is not None:
            check_writable_dir(cached.parent, "channel.cache_dir")  # before the trace, not after it
        ts = traced_scene(cfg)
        W, H, G, gains = traced_links(ts, cfg, nodes)
        channel_set = channel_set_of(cfg, W, H, G, draw_extras(cfg, nodes, gains), first)
        if cached is not None:
            save_channels(full_precision(channel_set, W, H, G), cached)
    scenes: list[TracedScene] = []

    def retrace(users: Node) -> tuple[np.ndarray, list[np.ndarray | None], dict[str, np.ndarray]]:
        if not scenes:
            scenes.append(traced_scene(cfg))
        W, _, G, gains = traced_links(scenes[0], cfg, replace(nodes, users=users), chain=False)
        return W, G, gains

    return SystemDraw(channel_set, nodes.users, [], propagation_of(cfg), cfg.scenario.user_clutter_db_per_m, retrace)


def full_precision(
    channel_set: ChannelSet, W: np.ndarray, H: list[np.ndarray], G: list[np.ndarray | None]
) -> ChannelSet:
    """`channel_set` with its links as traced (complex128), to keep: a later run in either precision reads them."""
    return replace(channel_set, W=W, H=H, G=G)
