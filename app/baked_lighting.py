"""The page's default lighting baked into per-face colours, for meshes that never move.

In software WebGL (SwiftShader) a lit ``MeshStandardMaterial`` pixel costs several times an
unlit one (``bench/page.py``: replacing the lab's lit materials by unlit ones of the same
colour saved 40 % of a frame). The lab's boxes never move and the page's default lights are
directional (or uniform), so what three.js computes for a flat-shaded face is one colour a
face, up to the terms that depend on where the camera is. This module computes that colour
on the server, in linear sRGB, with three.js r186's ``MeshStandardMaterial`` formulas (as in
its shader chunks ``lights_physical_pars_fragment`` and ``lights_fragment_begin``, read
from the program the page compiles):

- the lights of the page with ``SceneView.set_fancy_lighting(False)``: viser's
  ``DefaultLights`` (client/src/App.tsx: two directional lights, intensity 3.0 from
  [-0.2, 1.0, -0.2] and 0.4 from [0, -1, 0], both aimed at the origin, in three.js's Y-up
  world, outside viser's root node) and our hemisphere light (app.scene: sky (255, 255, 255),
  ground (120, 120, 110), intensity 1.6). viser's hemisphere light sits at its node's
  origin, and three.js takes a hemisphere light's direction from its world position, so its
  direction is the zero vector and every normal gets ``mix(ground, sky, 0.5)``;
- viser's root node rotates the Z-up world into three.js's Y-up one
  (``set_up_direction("+z")``, quaternion :data:`R_THREE_WORLD_WXYZ`);
- the material of viser's ``add_mesh_simple``: roughness 1, metalness 0, specular colour
  0.04, F90 1;
- per light: ``irradiance = saturate(n·l) × colour × intensity``, direct diffuse
  ``irradiance × BRDF_Lambert(c) × (1 − F_Schlick(v·h))``, direct specular
  ``irradiance × F × V_GGX_SmithCorrelated × D_GGX × multiScatteringCompensation``; the
  hemisphere's irradiance adds ``E × BRDF_Lambert(c) × (1 − FssEss − Fms·Ems)`` with the
  split-sum DFG terms (three.js reads them from a 16 × 16 table; here they are integrated
  with a fixed quadrature, :func:`dfg`).

The camera-dependent parts (the Fresnel factors and the specular lobe) are evaluated for one
reference view direction a face (the page's start camera), so they are exact there and a
little off from elsewhere: for a surface of roughness 1 they are a few percent of the face's
colour. The result goes through the same tone mapping (ACES filmic) and sRGB output as the
lit material, because ``MeshBasicMaterial`` is tone-mapped too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.tf.transforms import quaternion_to_matrix

# viser's root node ("" in the scene tree) for the default +Z up (viser _scene_api
# set_up_direction, sent by ViserServer at start): world → three.js world.
R_THREE_WORLD_WXYZ = (0.5, -0.5, 0.5, 0.5)
EPSILON = 1e-6  # three.js common.glsl.js


@dataclass(frozen=True)
class DirectionalLight:
    """A three.js DirectionalLight: ``position`` (three.js world) shines toward the origin."""
    position_three: tuple[float, float, float]
    intensity: float
    color: tuple[int, int, int] = (255, 255, 255)


@dataclass(frozen=True)
class HemisphereLight:
    """A three.js HemisphereLight; its direction is its world position, normalised (zero at
    the origin, where viser puts it)."""
    sky: tuple[int, int, int]
    ground: tuple[int, int, int]
    intensity: float
    position_three: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class StandardMaterial:
    """The parts of a MeshStandardMaterial the bake uses (viser's add_mesh_simple)."""
    roughness: float = 1.0
    metalness: float = 0.0
    specular: float = 0.04   # specularColor without IOR (non-physical material)
    f90: float = 1.0


DEFAULT_DIRECTIONAL = (DirectionalLight((-0.2, 1.0, -0.2), 3.0),
                       DirectionalLight((0.0, -1.0, 0.0), 0.4))


def srgb_to_linear(rgb8) -> np.ndarray:
    """8-bit sRGB → linear sRGB, as THREE.Color does for a colour given in sRGB."""
    c = np.asarray(rgb8, dtype=float) / 255.0
    return np.where(c < 0.04045, c * 0.0773993808, (c * 0.9478672986 + 0.0521327014) ** 2.4)


def linear_to_srgb8(linear) -> np.ndarray:
    """Linear sRGB (0..1) → 8-bit sRGB, as three.js's sRGBTransferOETF then the framebuffer."""
    c = np.clip(np.asarray(linear, dtype=float), 0.0, 1.0)
    s = np.where(c < 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)
    return np.round(s * 255.0).astype(np.uint8)


# three.js's ACESFilmicToneMapping matrices (tonemapping_pars_fragment), as matrices acting on
# column vectors: ACES_IN[:, j] is the j-th vec3 of the GLSL ACESInputMat.
ACES_IN = np.array([[0.59719, 0.07600, 0.02840],
                    [0.35458, 0.90834, 0.13383],
                    [0.04823, 0.01566, 0.83777]]).T
ACES_OUT = np.array([[1.60475, -0.10208, -0.00327],
                     [-0.53108, 1.10813, -0.07276],
                     [-0.07367, -0.00605, 1.07602]]).T


def rrt_and_odt_fit(c):
    """three.js's RRTAndODTFit, per channel."""
    return (c * (c + 0.0245786) - 0.000090537) / (c * (0.983729 * c + 0.4329510) + 0.238081)


def aces_filmic(color, exposure: float = 1.0) -> np.ndarray:
    """three.js's ACESFilmicToneMapping (tonemapping_pars_fragment; R3F's default) of linear
    colours (..., 3), saturated."""
    c = (np.asarray(color, dtype=float) * (exposure / 0.6)) @ ACES_IN.T
    return np.clip(rrt_and_odt_fit(c) @ ACES_OUT.T, 0.0, 1.0)


_M_IN_INV = np.linalg.inv(ACES_IN)
_M_OUT_INV = np.linalg.inv(ACES_OUT)
_RRT_MAX = 1.0 / 0.983729          # RRTAndODTFit's limit at +∞
_RRT_MIN = -0.000090537 / 0.238081  # its value at 0


def aces_filmic_inverse(y: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """The linear colour that :func:`aces_filmic` maps to ``y`` (..., 3), in closed form:
    the output matrix inverted, the RRT/ODT fit inverted per channel (a quadratic's positive
    root; clamped to the fit's range, so an unreachable colour gets the nearest channel
    values), the input matrix inverted. Negative where ``y`` lies outside what ACES shows."""
    z = np.clip(np.asarray(y, dtype=float) @ _M_OUT_INV.T, _RRT_MIN, _RRT_MAX * 0.999)
    a = 1.0 - 0.983729 * z
    b = 0.0245786 - 0.4329510 * z
    k = -(0.000090537 + 0.238081 * z)
    c = (-b + np.sqrt(np.maximum(b * b - 4 * a * k, 0.0))) / (2 * a)
    return (0.6 / exposure) * (c @ _M_IN_INV.T)


def three_to_world(v) -> np.ndarray:
    """A direction in three.js's world → viser's (Z-up) world."""
    w, x, y, z = R_THREE_WORLD_WXYZ
    return quaternion_to_matrix((x, y, z, w)).T @ np.asarray(v, dtype=float)


def f_schlick(f0, f90: float, dot_vh):
    """three.js's F_Schlick (the spherical-Gaussian form of (1 − v·h)^5)."""
    dot_vh = np.asarray(dot_vh, dtype=float)
    fresnel = np.exp2((-5.55473 * dot_vh - 6.98316) * dot_vh)
    return f0 * (1.0 - fresnel) + f90 * fresnel


def v_ggx_smith_correlated(alpha: float, dot_nl, dot_nv):
    a2 = alpha ** 2
    gv = dot_nl * np.sqrt(a2 + (1 - a2) * dot_nv ** 2)
    gl = dot_nv * np.sqrt(a2 + (1 - a2) * dot_nl ** 2)
    return 0.5 / np.maximum(gv + gl, EPSILON)


def d_ggx(alpha: float, dot_nh):
    a2 = alpha ** 2
    return a2 / (math.pi * (dot_nh ** 2 * (a2 - 1) + 1) ** 2)


def dfg(roughness: float, dot_nv, samples: int = 1024) -> np.ndarray:
    """The split-sum scale and bias (``dfg.x``, ``dfg.y``) of GGX specular for each
    ``dot_nv``: ∫ (1 − Fc) G_vis and ∫ Fc G_vis over GGX-importance-sampled half vectors
    (alpha = roughness², height-correlated Smith visibility, Fc = (1 − v·h)^5), with a fixed
    Hammersley point set (deterministic). What three.js's ``dfgLUT`` tabulates."""
    dot_nv = np.atleast_1d(np.asarray(dot_nv, dtype=float)).clip(1e-4, 1.0)
    alpha = roughness ** 2
    i = np.arange(samples)
    u1 = (i + 0.5) / samples
    bits = i.copy()  # radical inverse base 2
    u2 = np.zeros(samples)
    scale = 0.5
    while bits.any():
        u2 += (bits & 1) * scale
        bits >>= 1
        scale /= 2
    phi = 2 * math.pi * u1
    cos_t = np.sqrt((1 - u2) / (1 + (alpha ** 2 - 1) * u2))
    sin_t = np.sqrt(1 - cos_t ** 2)
    h = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t], axis=1)
    out = np.zeros((len(dot_nv), 2))
    for k, nv in enumerate(dot_nv):
        v = np.array([math.sqrt(1 - nv * nv), 0.0, nv])
        vh = h @ v
        l_dir = 2 * vh[:, None] * h - v
        nl, nh = l_dir[:, 2], h[:, 2]
        ok = (nl > 0) & (vh > 0)
        vis = v_ggx_smith_correlated(alpha, nl[ok], nv)
        g_vis = 4 * vis * nl[ok] * vh[ok] / nh[ok]
        fc = (1 - vh[ok]) ** 5
        out[k] = ((1 - fc) * g_vis).sum() / samples, (fc * g_vis).sum() / samples
    return out


def shade(base_rgb8, normals, views, material: StandardMaterial = StandardMaterial(),
          directional=DEFAULT_DIRECTIONAL,
          hemisphere: HemisphereLight | None = None, specular: bool = True) -> np.ndarray:
    """Linear outgoing radiance (before tone mapping) of faces of sRGB colour ``base_rgb8``
    with world normals ``normals`` (N × 3) seen along ``views`` (N × 3, surface → camera),
    as three.js's MeshStandardMaterial computes it for a flat-shaded face."""
    n = _unit(np.atleast_2d(normals))
    v = _unit(np.atleast_2d(views))
    base = srgb_to_linear(base_rgb8)
    diffuse_c = base * (1 - material.metalness)
    f0 = (1 - material.metalness) * material.specular + material.metalness * base
    rough = min(max(material.roughness, 0.0525), 1.0)
    alpha = rough ** 2
    dot_nv = np.clip((n * v).sum(1), 0.0, 1.0)
    fab = dfg(rough, dot_nv)
    ess = fab[:, 0] + fab[:, 1]
    compensation = 1 + f0 * (1 / ess[:, None] - 1)          # multiScatteringCompensation
    out = np.zeros((len(n), 3))
    for light in directional:
        l_dir = _unit(three_to_world(light.position_three)[None, :])[0]
        e = srgb_to_linear(light.color) * light.intensity
        dot_nl = np.clip(n @ l_dir, 0.0, 1.0)
        irradiance = dot_nl[:, None] * e
        half = _unit(l_dir[None, :] + v)
        dot_vh = np.clip((v * half).sum(1), 0.0, 1.0)
        dot_nh = np.clip((n * half).sum(1), 0.0, 1.0)
        fresnel = f_schlick(f0, material.f90, dot_vh[:, None])
        out += irradiance * diffuse_c / math.pi * (1 - fresnel)
        if specular:
            brdf = fresnel * (v_ggx_smith_correlated(alpha, dot_nl, dot_nv)
                              * d_ggx(alpha, dot_nh))[:, None]
            out += irradiance * brdf * compensation
    if hemisphere is not None:
        p = three_to_world(hemisphere.position_three)
        length = np.linalg.norm(p)
        direction = p / length if length > 0 else p   # three's Vector3.normalize of zero
        weight = 0.5 * (n @ direction) + 0.5
        sky, ground = srgb_to_linear(hemisphere.sky), srgb_to_linear(hemisphere.ground)
        irradiance = hemisphere.intensity * (ground + (sky - ground) * weight[:, None])
        fss_ess = f0 * fab[:, :1] + material.f90 * fab[:, 1:]
        ems = 1 - ess[:, None]
        f_avg = f0 + (1 - f0) * 0.047619
        fms = fss_ess * f_avg / (1 - ems * f_avg)
        out += irradiance * diffuse_c / math.pi * (1 - fss_ess - fms * ems)
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=1, keepdims=True), 1e-12)
