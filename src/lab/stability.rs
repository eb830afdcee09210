//! Where methods fail: the stability cases (`lab/stability/*.json`, measured by
//! `lab/suites/stability.json`) and the generator of `docs/stability.md` from a run of them.
//!
//! The case table ([`CASES`]) holds what no measurement can say: each case's title, what it
//! tests, why a method fails there and what to pick instead, and which tests in
//! `tests/stability.rs` hold it. Everything else in the document comes from the run: the
//! numbers (each row's), the verdicts (computed by [`breaks`]), the pictures (composed from
//! the run's images), the quoted bounds (read from `tests/stability.rs` itself) and the
//! refusals (parsed now).

use crate::lab::results::{method_name, specular_name, LabResults, Row};
use anyhow::{bail, Context};
use image::RgbaImage;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A test in `tests/stability.rs` that holds part of a case, and the constants it bounds by.
pub struct Assertion {
    /// The test function's name.
    pub test: &'static str,
    /// What it asserts, in words.
    pub asserts: &'static str,
    /// The `const` items of `tests/stability.rs` it compares against; the document quotes
    /// each one's value and the measurement written beside it.
    pub bounds: &'static [&'static str],
}

/// One stability case of `docs/stability.md`.
pub struct Case {
    /// The picture's file stem (`docs/images/stability/ID.png`) and the heading's anchor.
    pub id: &'static str,
    pub title: &'static str,
    /// What the case tests.
    pub shows: &'static str,
    /// Row scene names (file stems of `lab/stability/*.json`) that belong to the case.
    pub scenes: &'static [&'static str],
    /// Scenes under `lab/stability/` that the format refuses; the document quotes the error.
    pub refused: &'static [&'static str],
    pub assertions: &'static [Assertion],
    /// Why a method breaks here (hand-written; the verdict says which and where).
    pub why: &'static str,
    /// What a user should pick instead.
    pub instead: &'static str,
}

/// The cases, in the document's order.
pub const CASES: &[Case] = &[
    Case {
        id: "highlight-in-triangle",
        title: "A highlight inside a coarse triangle",
        shows: "A tight highlight (α = 200) whose peak falls inside a triangle of a coarse sphere \
                (rotated so that no vertex sits under it), from 8×4 to 64×32.",
        scenes: &["highlight-in-triangle"],
        refused: &[],
        assertions: &[
            Assertion {
                test: "highlight_gouraud_misses_the_peak",
                asserts: "at 8×4, Gouraud's brightest pixel stays below the ground truth's \
                          peak, and Phong's reaches it",
                bounds: &["GOURAUD_PEAK_SHARE_MAX", "PHONG_PEAK_SHARE_MIN"],
            },
            Assertion {
                test: "highlight_phong_interior_matches_reference",
                asserts: "at 64×32, Phong inside the silhouette is within a FLIP bound of the \
                          ground truth; Gouraud at 8×4 is not (negative control)",
                bounds: &["PHONG_HIGHLIGHT_FLIP_MAX"],
            },
        ],
        why: "Gouraud evaluates the lighting at the vertices only and interpolates the colours. \
              When the highlight is narrower than a triangle and its peak lies between vertices, \
              no vertex sees it. The interpolated colour then never gets brighter than the \
              brightest vertex, so the highlight is dimmed or lost. Flat shading uses one normal \
              per facet, so the highlight lights whole facets or none.",
        instead: "Phong (per-fragment) shading. It finds the peak at any tessellation: the test \
                  measures 100 % of the true peak at 8×4, against Gouraud's 59 %. A coarse mesh \
                  still bends its normals and outline, so Phong holds inside the surface from \
                  64×32. Gouraud needs vertices closer together than the highlight is wide, \
                  and it is still over the budget at 64×32.",
    },
    Case {
        id: "mach-bands",
        title: "Mach bands of flat and Gouraud",
        shows: "A matte sphere (k_s = 0) under a directional light: a slowly varying diffuse \
                surface, on meshes from 8×4 to 64×32.",
        scenes: &["mach-bands"],
        refused: &[],
        assertions: &[Assertion {
            test: "mach_bands_flat_worst_gouraud_between_phong_best",
            asserts: "at 16×8, flat shading's error inside the silhouette is above a bound. \
                      Gouraud's is lower than flat's, Phong's lowest, and each falls from \
                      16×8 to 64×32",
            bounds: &["FLAT_MACH_FLIP_MIN", "PHONG_MACH_FLIP_MAX"],
        }],
        why: "Flat shading is constant per facet, so the intensity steps at every edge. Gouraud \
              is continuous, but its slope changes at every edge. The eye exaggerates both \
              (Mach bands), and the heatmaps show the error lined up along the facet edges.",
        instead: "Phong shading, or Gouraud on a finer mesh. Its error falls with the square of \
                  the edge length. Use flat only where the surface really is faceted (a cube).",
    },
    Case {
        id: "spot-cone-coarse",
        title: "A spot cone's edge on a coarse plane",
        shows: "A hard-edged spot cone (exponent 0) on a floor of 1, 4, 16 and 64 subdivisions.",
        scenes: &["spot-cone-coarse"],
        refused: &[],
        assertions: &[Assertion {
            test: "spot_cone_gouraud_loses_the_cone_phong_keeps_it",
            asserts: "on the single-quad floor, Phong and flat draw the cone within a FLIP \
                      bound of the ground truth. Gouraud misses the cone entirely (it is no \
                      brighter than the ambient floor), because every vertex lies outside the cone",
            bounds: &["PHONG_SPOT_FLIP_MAX", "GOURAUD_SPOT_FLIP_MIN"],
        }],
        why: "The cone's edge is a discontinuity in f_spot. Gouraud samples f_spot at the \
              vertices. With vertices far apart the cone falls between them and vanishes, or \
              shows as a blurred polygon. A plane's face normal is its true normal, so flat \
              shading is exact here, like Phong.",
        instead: "Phong or flat on any mesh. Gouraud only when the mesh is much finer than the \
                  cone's footprint, and even then the edge stays a staircase of triangles.",
    },
    Case {
        id: "grazing-maps",
        title: "Textures at a grazing view, with and without mipmaps; bump maps at level 0",
        shows: "A checker floor seen at a grazing angle, sampled with and without mipmaps, and a \
                brick bump map (and its derived normal map) on the same floor. Bump and normal \
                maps are sampled at level 0 by rule (docs/textures.md), so their aliasing at a \
                distance is part of the ground truth too; MSAA 4 is measured against the \
                4-sample ground truth.",
        scenes: &[
            "grazing-checker-mipmaps",
            "grazing-checker-nomips",
            "grazing-bump",
        ],
        refused: &[],
        assertions: &[
            Assertion {
                test: "grazing_checker_without_mipmaps_aliases",
                asserts: "compared with the mipmapped ground truth (the filtered answer), the \
                          GPU's frame without mipmaps is far worse than the mipmapped one",
                bounds: &["NOMIP_OVER_MIP_FLIP_RATIO_MIN", "MIP_GRAZING_FLIP_MAX"],
            },
            Assertion {
                test: "grazing_bump_matches_reference",
                asserts: "the GPU's bump map at a grazing view agrees with the ground truth, \
                          which samples it at level 0 too; the same floor without the map fails \
                          the bound (negative control)",
                bounds: &["BUMP_GRAZING_FLIP_MAX"],
            },
        ],
        why: "Read the table with care here: each row is measured against the ground truth of \
              its own sampling rule. Without mipmaps, one texel lookup per pixel stands for the \
              many texels a distant pixel covers, so the far checker turns into moiré noise. The \
              ground truth without mipmaps makes the same noise, so those rows hold. Against the \
              filtered answer (the mipmapped ground truth) the same frame is about 11 times \
              worse than the mipmapped one (the test below). The mipmapped rows break only \
              narrowly: the GPU picks the level from derivatives per 2×2 pixel quad, the \
              ground truth from exact ray differentials, and near the horizon the two levels \
              differ. Bump and normal maps must stay at \
              level 0: a mip of heights is not the derivative of a mip of normals. Every \
              renderer therefore aliases the far bricks, and agreement with the reference does \
              not mean the frame is free of aliasing. MSAA 4 does not cure it on the GPU. \
              Hardware multisampling shades once per pixel and multiplies only the coverage, \
              while the 4-sample ground truth shades every sample. Against that supersampled \
              answer, the MSAA 4 rows are worse than the single-sample ones.",
        instead: "Leave `mipmaps` on (the default) for diffuse maps. For bump or normal maps seen \
                  at grazing angles, lower `bump_scale` on distant surfaces. MSAA smooths edges, \
                  not shading. Gouraud ignores both maps (with a warning), so it is no remedy.",
    },
    Case {
        id: "shininess",
        title: "Shininess 0, 1, 10⁴ and 10⁶",
        shows: "The same sphere with α = 0 (the specular is a step: full wherever n·l > 0), α = 1 \
                (broad), α = 10⁴ (a pinpoint), and α = 10⁶, which the format refuses: α is \
                capped at 10000.",
        scenes: &["shininess-0", "shininess-1", "shininess-10000"],
        refused: &["refused/shininess-1e6"],
        assertions: &[
            Assertion {
                test: "shininess_extremes_are_finite_and_phong_matches",
                asserts: "for α = 0, 1 and 10⁴, every method's float output is finite. Phong at \
                          64×32 is within a FLIP bound of the ground truth",
                bounds: &["PHONG_SHININESS_FLIP_MAX"],
            },
            Assertion {
                test: "shininess_1e6_is_refused_with_its_path",
                asserts: "the 10⁶ scene is refused at parse time, at `materials.shiny.shininess`; \
                          the same scene with 10⁴ parses (negative control)",
                bounds: &[],
            },
        ],
        why: "α = 0 makes the specular a step at the terminator, which any method can draw. Its \
              edge is where the terminator falls, so coarse meshes move it. α = 10⁴ concentrates \
              the highlight into a few pixels. f32 rounding of r·v near 1 is then raised to the \
              10⁴th power, and Gouraud and flat miss the pinpoint. An α beyond 10⁴ would be \
              narrower than a pixel, and pow() in f32 would underflow to 0 almost everywhere, so \
              the format refuses it rather than render noise.",
        instead: "Per-fragment Phong for α above about 100. To model a mirror, use \
                  `reflectivity` with an environment, not a huge α.",
    },
    Case {
        id: "light-singularities",
        title: "A light on the surface and inside it; attenuation with c = 0",
        shows: "A point light exactly on the sphere's surface with f_att = 1/d² (c = 0), and a \
                point light inside the sphere with f_att = 1/d, on meshes of 16×8 and 64×32. \
                As d → 0 the lighting would divide by zero without the guards \
                (docs/renderer.md): d ≥ 1e-6 and a denominator ≥ 1e-6.",
        scenes: &["light-on-surface", "light-inside"],
        refused: &[],
        assertions: &[Assertion {
            test: "light_singularities_stay_finite",
            asserts: "every method's float output is finite in both scenes at both meshes. \
                          With the light on the surface, the ground truth and Gouraud have no \
                          saturated pixel, Phong at 16×8 has a white spot, and the spot shrinks \
                          at 64×32. With the light inside, Phong is within a FLIP bound of the \
                          ground truth; with that light moved outside it is not (negative control)",
            bounds: &["PHONG_FACET_WHITE_MIN", "PHONG_INSIDE_FLIP_MAX"],
        }],
        why: "The light is on the exact sphere, so the chord from any other surface point to it \
              runs inside the sphere: n·l < 0 everywhere, and the ground truth is unlit (only \
              the guard's single point l = n could be lit). A tessellated sphere's facets lie \
              inside the exact sphere, so the light is just outside them, at a tiny d. Under \
              Phong and flat, 1/d² then saturates a white spot that the true surface does not \
              have. The spot shrinks as the mesh gets finer (304 white pixels at 16×8, 30 at \
              64×32, in the test). Gouraud evaluates at the vertices, which lie on the sphere, \
              so it agrees with the truth here by luck. A light inside a closed surface lights \
              only its inside: every outer point faces away (n·l < 0) and takes only the other \
              light. Every output stays finite.",
        instead: "Keep lights off surfaces, or give them a non-zero constant attenuation \
                  (c = 1 caps f_att at 1). Then no method amplifies the mesh's distance from the \
                  true surface. If a light must touch a surface, use a fine mesh.",
    },
    Case {
        id: "scale-depth",
        title: "Huge and tiny scene scales; near/far ratios and depth precision",
        shows: "A sphere on a floor at unit scale, scaled by 10⁻³ and by 10³ (camera, light and \
                near/far scaled with it). Then two floors 0.0002 apart, drawn with near/far \
                0.5/20 and with 10⁻⁵/10⁴.",
        scenes: &[
            "scale-unit",
            "scale-tiny",
            "scale-huge",
            "near-far-sane",
            "near-far-extreme",
        ],
        refused: &[],
        assertions: &[
            Assertion {
                test: "scale_does_not_change_the_image",
                asserts: "with Phong, the 10⁻³ and 10³ scenes render within a bound of the \
                          unit-scale frame on the GPU",
                bounds: &["SCALE_FLIP_MAX"],
            },
            Assertion {
                test: "extreme_near_far_z_fights",
                asserts: "with near/far 0.5/20 the upper floor wins everywhere (within a bound of \
                          the ground truth). With 10⁻⁵/10⁴ the lower floor shows through on a \
                          measured share of the pixels, while the ground truth, which has no depth \
                          buffer, shows none",
                bounds: &["SANE_DEPTH_FLIP_MAX", "EXTREME_LOWER_SHARE_MIN"],
            },
        ],
        why: "Lighting depends only on directions and on ratios of distances. With attenuation \
              constant the scale cancels, and f32 keeps seven digits at any magnitude. The \
              absolute guards (1e-6) would only bite at scales near 10⁻⁶. Depth does not scale \
              away. A perspective depth buffer spends its precision near the near plane, and \
              the depth step at distance z is about z²/near × 2⁻²⁴. With near = 10⁻⁵ it is \
              larger than the two floors' 0.0002 gap along the view ray, so they fight: the \
              lower floor wins on about half the pixels. This is the same \
              for every shading method, since depth is not shading.",
        instead: "Put near as far out as the scene allows; far/near below 10⁴ is comfortable \
                  (the scene's warnings flag ratios over 10⁶). Keep coplanar layers apart by \
                  more than the depth step, or merge them. Scale does not matter otherwise.",
    },
    Case {
        id: "degenerate-uvs",
        title: "Degenerate UVs and tangents",
        shows:
            "A normal-mapped strip of four triangles. The left two have good UVs. On the right, \
                one triangle has zero-area UVs (collinear) and one has collapsed UVs (all three \
                corners at one point), so MikkTSpace has no u direction to follow there.",
        scenes: &["degenerate-uvs"],
        refused: &[],
        assertions: &[Assertion {
            test: "degenerate_uvs_stay_finite",
            asserts: "the float output is finite for every method. Phong agrees with the ground \
                      truth (which uses the same tangents) within a FLIP bound, and the degenerate \
                      half is lit, not black",
            bounds: &["DEGENERATE_UV_FLIP_MAX"],
        }],
        why:
            "A tangent frame needs ∂P/∂u. Where the UVs have no area it is undefined, and a naive \
              division makes NaN, which would blacken or poison whole pixels. MikkTSpace falls \
              back to a frame built from the normal alone. The map then tilts the normal by a \
              fixed, meaningless direction, finite but not what the artist meant. In the \
              pictures the right half shows the map smeared along a line (zero-area UVs) and \
              one texel spread over a triangle (collapsed UVs), alike in the GPU and the ground \
              truth. Phong's and flat's small error is spread evenly over both halves: the \
              8-bit normal map filtered in f32 against f64, as on any normal-mapped surface. \
              Gouraud ignores the map, which is why it breaks here.",
        instead: "Fix the UVs in the asset. The renderer only guarantees a finite, stable result, \
                  not a meaningful relief, on zero-area UV triangles.",
    },
    Case {
        id: "mirrored-uvs",
        title: "Mirrored UVs and mirroring transforms under a normal map",
        shows: "The built-in mirror quad (a UV island mirrored in u, MikkTSpace tangents with \
                w = −1 on one half) and a normal-mapped sphere under a mirroring transform \
                (scale x by −1) beside its unmirrored twin.",
        scenes: &["mirrored-uvs-quad", "mirrored-transform-normal-map"],
        refused: &[],
        assertions: &[Assertion {
            test: "mirrored_uvs_match_reference",
            asserts: "with Phong, both scenes are within a FLIP bound of the ground truth; a \
                      green-flipped normal map fails the same bound (negative control)",
            bounds: &["MIRRORED_FLIP_MAX"],
        }],
        why: "A mirrored island reverses the UV winding, so B = w·(N × T) must flip with w. A \
              mirroring transform reverses the winding on screen, so the renderer negates w \
              again. Miss either, and the relief on that half is lit from the wrong side (bumps \
              become dents). Both renderers keep it right.",
        instead: "Nothing to change for users. Gouraud ignores normal maps (with a warning), and \
                  flat shading tilts facet normals, which shows the relief only roughly.",
    },
    Case {
        id: "double-sided",
        title: "Double-sided back faces",
        shows: "Two planes seen from behind: the left `double_sided: true` (drawn, its normal \
                flipped to face the viewer and lit by a light on that side), the right \
                `double_sided: false` (culled).",
        scenes: &["double-sided"],
        refused: &[],
        assertions: &[Assertion {
            test: "double_sided_back_faces_lit_single_sided_culled",
            asserts: "for every method, the double-sided plane's centre is lit (green) and the \
                      single-sided plane's centre is the background. Phong is within a FLIP bound \
                      of the ground truth",
            bounds: &["DOUBLE_SIDED_FLIP_MAX"],
        }],
        why: "Nothing breaks when the renderer keeps the rule. A back face seen from behind has \
              n·v < 0, so without the flip n·l would be negative and the face would be black. \
              Gouraud has to carry both sides' lighting per vertex and pick one by `front_facing`.",
        instead: "Use `double_sided: true` for open surfaces (planes, leaves, glTF with \
                  doubleSided), and leave it off for closed meshes: culling halves the fragments \
                  shaded.",
    },
];

/// A row breaks when its error inside the surfaces (pixels at least 2 from a silhouette) is
/// over the budget in mean FLIP, or when more than this share (%) of those pixels are off by
/// more than one unit: a visible defect that a low mean could hide. Silhouettes are left out
/// because a tessellated outline differs from the exact one under every method alike.
pub const INTERIOR_LIMIT_PCT: f64 = 5.0;

/// Why `row` breaks under `budget`, or `None` when it holds.
pub fn breaks(row: &Row, budget: f64) -> Option<String> {
    let mut why = Vec::new();
    if row.flip_interior > budget {
        why.push(format!("FLIP {:.4}", row.flip_interior));
    }
    if row.pct_over_1_interior > INTERIOR_LIMIT_PCT {
        why.push(format!("{:.1} % over 1", row.pct_over_1_interior));
    }
    (!why.is_empty()).then(|| why.join(", "))
}

/// The mesh column: `S×R`, a plane's subdivisions, or `—` for meshes the lab does not tessellate.
fn mesh_label(row: &Row) -> String {
    match (row.segments, row.rings) {
        (Some(s), Some(r)) => format!("{s}×{r}"),
        (Some(s), None) => format!("{s}"),
        _ => "—".into(),
    }
}

/// One configuration, as the verdict names it.
fn config_label(row: &Row) -> String {
    let mut parts = vec![row.scene.clone()];
    if row.segments.is_some() {
        parts.push(mesh_label(row));
    }
    if row.msaa != 1 {
        parts.push(format!("MSAA {}", row.msaa));
    }
    if !row.variant.is_empty() {
        parts.push(row.variant.clone());
    }
    parts.join(" ")
}

/// The header of each case's table; [`table_row`] writes the cells in this order.
pub const TABLE_HEADER: &str = "| scene | method | mesh | specular | msaa | variant | flip_mean | max_abs | pct_over_1 | flip_interior | pct_over_1_interior | frame_ms | verdict |";

fn table_row(row: &Row, budget: f64) -> String {
    let verdict = if breaks(row, budget).is_some() {
        "breaks"
    } else {
        "holds"
    };
    format!(
        "| {} | {} | {} | {} | {} | {} | {:.4} | {} | {:.2} | {:.4} | {:.2} | {:.2} | {} |",
        row.scene,
        method_name(row.method),
        mesh_label(row),
        specular_name(row.specular),
        row.msaa,
        if row.variant.is_empty() {
            "—"
        } else {
            &row.variant
        },
        row.flip_mean,
        row.max_abs,
        row.pct_over_1,
        row.flip_interior,
        row.pct_over_1_interior,
        row.frame_ms,
        verdict
    )
}

/// The verdict of a case, computed from its rows: per method, the configurations that break
/// and why, or that it held everywhere measured.
fn verdict(rows: &[&Row], budget: f64) -> String {
    let mut by_method: BTreeMap<crate::scene::Shading, (usize, Vec<String>)> = BTreeMap::new();
    for row in rows {
        let entry = by_method.entry(row.method).or_default();
        entry.0 += 1;
        if let Some(why) = breaks(row, budget) {
            entry.1.push(format!("{} ({why})", config_label(row)));
        }
    }
    let mut out = String::new();
    for (method, (count, broken)) in by_method {
        let name = method_name(method);
        if broken.is_empty() && count == 1 {
            let _ = writeln!(out, "- **{name} holds** in the one configuration measured.");
        } else if broken.is_empty() {
            let _ = writeln!(
                out,
                "- **{name} holds** in all {count} configurations measured."
            );
        } else {
            let _ = writeln!(
                out,
                "- **{name} breaks** in {} of {count} configurations: {}.",
                broken.len(),
                broken.join("; ")
            );
        }
    }
    out
}

/// The command line as a user types it: the binary's path shortened to `shadelab`.
fn command_line(command: &str) -> String {
    match command.split_once(' ') {
        Some((program, rest)) if program.ends_with("shadelab") => format!("shadelab {rest}"),
        _ => command.to_string(),
    }
}

/// The checkout: where `lab/` and `tests/stability.rs` are (`suite::checkout_root`, the current
/// directory).
fn source_root() -> PathBuf {
    super::suite::checkout_root()
}

/// `const NAME: T = VALUE; // comment` in `source`: the value and the comment after it (the
/// measurement the project's rule puts beside every bound).
pub fn quote_const(source: &str, name: &str) -> Option<(String, String)> {
    let key = format!("const {name}:");
    let line = source.lines().find(|l| l.trim_start().starts_with(&key))?;
    let (_, rest) = line.split_once('=')?;
    let (value, comment) = match rest.split_once(';') {
        Some((v, c)) => (v, c),
        None => (rest, ""),
    };
    let comment = comment.trim().trim_start_matches("//").trim();
    Some((value.trim().to_string(), comment.to_string()))
}

/// The errors the format gives for the scene `lab/stability/NAME.json`, one `path: message` a
/// line; an error when the scene parses after all (the case would be lying).
pub fn refusal(name: &str) -> anyhow::Result<String> {
    let path = source_root()
        .join("lab/stability")
        .join(format!("{name}.json"));
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    match crate::scene::parse_scene(&text) {
        Ok(_) => bail!("{} parses, but its case says it is refused", path.display()),
        Err(errors) => Ok(errors
            .0
            .iter()
            .map(|e| format!("{}: {}", e.path, e.message))
            .collect::<Vec<_>>()
            .join("\n")),
    }
}

/// The ground truth image the run wrote for each row: `images/SCENE-GGG-truth.png`, where GGG
/// counts the run's reference groups (one per scene, specular model, MSAA and variant), whose
/// rows the runner writes consecutively and in that order.
fn truth_images(results: &LabResults) -> Vec<String> {
    let mut g: usize = 0;
    let mut last: Option<(&str, crate::scene::SpecularModel, u32, &str)> = None;
    results
        .rows
        .iter()
        .map(|r| {
            let key = (r.scene.as_str(), r.specular, r.msaa, r.variant.as_str());
            if let Some(previous) = last {
                if previous != key {
                    g += 1;
                }
            }
            last = Some(key);
            format!("images/{}-{g:03}-truth.png", r.scene)
        })
        .collect()
}

fn open(path: &Path) -> anyhow::Result<RgbaImage> {
    Ok(image::open(path)
        .with_context(|| format!("reading the run's image {}", path.display()))?
        .to_rgba8())
}

/// The rows a picture strip shows for one scene: per method, the first measured configuration
/// at the coarsest mesh (where failures show), one sample and the first variant.
fn shown_rows<'a>(rows: &[&'a Row]) -> Vec<&'a Row> {
    let mut shown: BTreeMap<crate::scene::Shading, &'a Row> = BTreeMap::new();
    for row in rows {
        let key = |r: &Row| (r.msaa != 1, r.segments.unwrap_or(0), r.variant.clone());
        shown
            .entry(row.method)
            .and_modify(|best| {
                if key(row) < key(best) {
                    *best = row;
                }
            })
            .or_insert(row);
    }
    shown.into_values().collect()
}

const GAP: u32 = 4;
const STRIP_BACKGROUND: image::Rgba<u8> = image::Rgba([40, 40, 40, 255]);

/// Composes the case's picture: one line per scene, ground truth | each method's frame | each
/// method's diff heatmap, copied from the run's images.
fn compose_strip(
    lab_out: &Path,
    per_scene: &[(String, Vec<&Row>)],
    truth_of: &dyn Fn(&Row) -> String,
) -> anyhow::Result<(RgbaImage, Vec<String>)> {
    let mut lines: Vec<Vec<RgbaImage>> = Vec::new();
    let mut captions = Vec::new();
    for (scene, rows) in per_scene {
        let shown = shown_rows(rows);
        let Some(first) = shown.first() else {
            continue;
        };
        let mut line = vec![open(&lab_out.join(truth_of(first)))?];
        for row in &shown {
            line.push(open(&lab_out.join(&row.image))?);
        }
        for row in &shown {
            line.push(open(&lab_out.join(&row.diff))?);
        }
        let methods: Vec<String> = shown
            .iter()
            .map(|r| {
                let config = config_label(r);
                let config = config.strip_prefix(scene.as_str()).unwrap_or(&config);
                format!("{}{config}", method_name(r.method))
            })
            .collect();
        captions.push(format!(
            "`{scene}`: ground truth | {} | their error heatmaps",
            methods.join(" | ")
        ));
        lines.push(line);
    }
    let width = lines
        .iter()
        .map(|l| l.iter().map(|i| i.width() + GAP).sum::<u32>() + GAP)
        .max()
        .unwrap_or(1);
    let height = lines
        .iter()
        .map(|l| l.iter().map(|i| i.height()).max().unwrap_or(0) + GAP)
        .sum::<u32>()
        + GAP;
    let mut canvas = RgbaImage::from_pixel(width, height, STRIP_BACKGROUND);
    let mut y = GAP;
    for line in &lines {
        let mut x = GAP;
        for img in line {
            image::imageops::overlay(&mut canvas, img, x as i64, y as i64);
            x += img.width() + GAP;
        }
        y += line.iter().map(|i| i.height()).max().unwrap_or(0) + GAP;
    }
    Ok((canvas, captions))
}

/// `path` relative to `base` when it lies under it, else as given.
fn relative(path: &Path, base: &Path) -> String {
    path.strip_prefix(base)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

/// Writes `doc` (markdown) and one picture per case into `images` from a stability run's
/// results and the images the run left in `lab_out/images/`. Every case must have rows
/// (a case without measurements is an error, not an empty section).
pub fn write_doc(
    results: &LabResults,
    lab_out: &Path,
    doc: &Path,
    images: &Path,
) -> anyhow::Result<()> {
    let tests_path = source_root().join("tests/stability.rs");
    let tests = std::fs::read_to_string(&tests_path)
        .with_context(|| format!("reading {}", tests_path.display()))?;
    std::fs::create_dir_all(images).with_context(|| format!("creating {}", images.display()))?;
    let doc_dir = doc.parent().unwrap_or(Path::new(""));
    let budget = results.budget;
    let truths = truth_images(results);
    let truth_of = |row: &Row| -> String {
        results
            .rows
            .iter()
            .position(|r| std::ptr::eq(r, row))
            .map(|i| truths[i].clone())
            .unwrap_or_default()
    };

    let mut out = String::new();
    let _ = writeln!(out, "# Where methods fail\n");
    let _ = writeln!(
        out,
        "Generated by `{}` on {} ({}; adapter {}; suite `{}`{}). Do not edit: the numbers, \
         pictures, verdicts and quoted bounds come from that run, `tests/stability.rs` and the \
         case table in `src/lab/stability.rs`. The scenes are `lab/stability/*.json`.\n",
        command_line(&results.command),
        jiff::Timestamp::now().strftime("%Y-%m-%d %H:%M UTC"),
        results.machine,
        results.adapter,
        results.suite,
        if results.complete {
            ""
        } else {
            "; **interrupted: partial results**"
        }
    );
    let _ = writeln!(
        out,
        "Each case shows every method's error against the f64 ground truth. `flip_mean`, \
         `max_abs` and `pct_over_1` cover the whole frame; the `_interior` columns count only \
         pixels at least 2 pixels from a silhouette. `frame_ms` is the median of at least {} interleaved rounds. \
         The method varies on the case's first object (`objects[0]`); other objects keep the \
         scene's own. A configuration **breaks** when, inside the surfaces, its mean FLIP \
         (`flip_interior`) is over the budget ({budget}) or more than {INTERIOR_LIMIT_PCT} % of its \
         pixels (`pct_over_1_interior`) are off by more than one unit. The silhouettes are left \
         out of the verdict because a tessellated outline differs from the exact one under every \
         method alike; `flip_mean` includes them (it is what `\"auto\"` budgets). The tests named \
         under each case hold the assertions on the real GPU and the real reference; each bound \
         is quoted with the value measured when it was set.\n",
        results.runs
    );
    for (i, case) in CASES.iter().enumerate() {
        let _ = writeln!(out, "- [{}. {}](#{})", i + 1, case.title, case.id);
    }
    out.push('\n');

    for (i, case) in CASES.iter().enumerate() {
        let rows: Vec<&Row> = results
            .rows
            .iter()
            .filter(|r| case.scenes.contains(&r.scene.as_str()))
            .collect();
        if rows.is_empty() {
            bail!(
                "case `{}`: the run has no rows of its scenes {:?}",
                case.id,
                case.scenes
            );
        }
        let _ = writeln!(
            out,
            "<a id=\"{}\"></a>\n## {}. {}\n",
            case.id,
            i + 1,
            case.title
        );
        let _ = writeln!(out, "**What it tests.** {}\n", case.shows);

        let per_scene: Vec<(String, Vec<&Row>)> = case
            .scenes
            .iter()
            .map(|s| {
                (
                    s.to_string(),
                    rows.iter().copied().filter(|r| r.scene == *s).collect(),
                )
            })
            .collect();
        let (strip, captions) = compose_strip(lab_out, &per_scene, &truth_of)?;
        let picture = images.join(format!("{}.png", case.id));
        strip
            .save(&picture)
            .with_context(|| format!("writing {}", picture.display()))?;
        let _ = writeln!(out, "![{}]({})\n", case.title, relative(&picture, doc_dir));
        for caption in &captions {
            let _ = writeln!(out, "- {caption}");
        }
        out.push('\n');

        let _ = writeln!(out, "{TABLE_HEADER}");
        let _ = writeln!(out, "|{}", "---|".repeat(13));
        for row in &rows {
            let _ = writeln!(out, "{}", table_row(row, budget));
        }
        out.push('\n');

        for name in case.refused {
            let errors = refusal(name)?;
            let _ = writeln!(
                out,
                "`lab/stability/{name}.json` is refused before anything renders:\n\n```text\n{errors}\n```\n"
            );
        }

        let _ = writeln!(out, "**Held by the tests** (`tests/stability.rs`):\n");
        for a in case.assertions {
            if !tests.contains(&format!("fn {}(", a.test)) {
                bail!(
                    "case `{}`: tests/stability.rs has no test `{}`",
                    case.id,
                    a.test
                );
            }
            let mut bounds = Vec::new();
            for b in a.bounds {
                let (value, measured) = quote_const(&tests, b).with_context(|| {
                    format!("case `{}`: tests/stability.rs has no `const {b}`", case.id)
                })?;
                bounds.push(if measured.is_empty() {
                    format!("`{b} = {value}`")
                } else {
                    format!("`{b} = {value}` ({measured})")
                });
            }
            let bounds = if bounds.is_empty() {
                String::new()
            } else {
                format!(" Bounds: {}.", bounds.join("; "))
            };
            let _ = writeln!(out, "- `{}`: {}.{bounds}", a.test, a.asserts);
        }
        out.push('\n');

        let _ = writeln!(
            out,
            "**Verdict** (from the numbers above):\n\n{}",
            verdict(&rows, budget)
        );
        let _ = writeln!(out, "**Why.** {}\n", case.why);
        let _ = writeln!(out, "**Pick instead.** {}\n", case.instead);
    }
    if let Some(parent) = doc.parent() {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    std::fs::write(doc, out).with_context(|| format!("writing {}", doc.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Shading;

    fn temp_dir(what: &str) -> PathBuf {
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos());
        let dir = std::env::temp_dir().join(format!(
            "shadelab-stability-{what}-{}-{nanos}",
            std::process::id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn row(scene: &str, method: Shading, segments: Option<u32>, k: f64) -> Row {
        let stem = format!("{scene}-{}-{}", method_name(method), segments.unwrap_or(0));
        Row {
            triangles: 100,
            frame_ms: 1.25 + k,
            flip_mean: 0.001 * k,
            max_abs: (10.0 * k) as u8,
            pct_over_1: 0.5 * k,
            mean_abs: 0.1,
            pct_over_2: 0.1,
            flip_interior: 0.0009 * k,
            pct_over_1_interior: 1.5 * k,
            extent_px: 100.0,
            image: format!("images/{stem}.png"),
            diff: format!("images/{stem}-diff.png"),
            ..crate::lab::results::sample_row(scene, method, segments)
        }
    }

    /// A synthetic run of every case's scenes, with its images written to `out`.
    fn synthetic(out: &Path) -> LabResults {
        let mut rows = Vec::new();
        let mut k = 0.5;
        for case in CASES {
            for scene in case.scenes {
                for method in Shading::ALL {
                    for segments in [Some(8), Some(32)] {
                        rows.push(row(scene, method, segments, k));
                        k += 0.37;
                    }
                }
            }
        }
        std::fs::create_dir_all(out.join("images")).unwrap();
        let tile = RgbaImage::from_pixel(8, 6, image::Rgba([200, 100, 50, 255]));
        for r in &rows {
            tile.save(out.join(&r.image)).unwrap();
            tile.save(out.join(&r.diff)).unwrap();
        }
        let results = LabResults {
            command: "shadelab lab --suite stability --write-docs".into(),
            suite: "stability".into(),
            complete: true,
            machine: "test machine".into(),
            adapter: "test adapter".into(),
            versions: Default::default(),
            runs: 3,
            budget: 0.005,
            seconds: 1.0,
            rows,
            features: vec![],
            bounds: vec![],
            auto: vec![],
            floors: Vec::new(),
            aa_control: None,
            timings: Vec::new(),
            plan: crate::timing::Plan::LAB,
            load: Default::default(),
            x_axis: Default::default(),
        };
        for truth in truth_images(&results) {
            tile.save(out.join(truth)).unwrap();
        }
        results
    }

    /// Every table line of `doc` matches a row of `results` in every number it prints (to the
    /// precision printed), and every row appears once.
    fn check_numbers(doc: &str, results: &LabResults) -> Result<(), String> {
        let mut seen = 0;
        for line in doc.lines() {
            let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
            if cells.len() != 13 || cells[0] == "scene" || cells[0].starts_with("---") {
                continue;
            }
            let num = |i: usize| -> Result<f64, String> {
                cells[i].parse::<f64>().map_err(|e| format!("{line}: {e}"))
            };
            let matching: Vec<&Row> = results
                .rows
                .iter()
                .filter(|r| {
                    r.scene == cells[0]
                        && method_name(r.method) == cells[1]
                        && mesh_label(r) == cells[2]
                        && r.msaa.to_string() == cells[4]
                })
                .collect();
            let [r] = matching.as_slice() else {
                return Err(format!("{line}: {} rows match", matching.len()));
            };
            let close = |printed: f64, actual: f64, half_ulp: f64| {
                (printed - actual).abs() <= half_ulp * 1.0001
            };
            if !(close(num(6)?, r.flip_mean, 5e-5)
                && num(7)? == r.max_abs as f64
                && close(num(8)?, r.pct_over_1, 5e-3)
                && close(num(9)?, r.flip_interior, 5e-5)
                && close(num(10)?, r.pct_over_1_interior, 5e-3)
                && close(num(11)?, r.frame_ms, 5e-3))
            {
                return Err(format!("{line}: differs from {r:?}"));
            }
            let verdict = if breaks(r, results.budget).is_some() {
                "breaks"
            } else {
                "holds"
            };
            if cells[12] != verdict {
                return Err(format!("{line}: verdict should be {verdict}"));
            }
            seen += 1;
        }
        if seen != results.rows.len() {
            return Err(format!(
                "{seen} table lines for {} rows",
                results.rows.len()
            ));
        }
        Ok(())
    }

    #[test]
    fn the_doc_has_every_case_its_images_and_the_rows_numbers() {
        let out = temp_dir("run");
        let docs = temp_dir("docs");
        let results = synthetic(&out);
        let doc = docs.join("stability.md");
        let images = docs.join("images/stability");
        write_doc(&results, &out, &doc, &images).unwrap();
        let text = std::fs::read_to_string(&doc).unwrap();
        for case in CASES {
            assert!(text.contains(case.title), "{} missing", case.id);
            assert!(text.contains(case.why), "{}: no why", case.id);
            for a in case.assertions {
                assert!(text.contains(&format!("`{}`", a.test)), "{}", a.test);
            }
        }
        assert!(text.contains("shadelab lab --suite stability --write-docs"));
        // Every picture the doc links exists and decodes.
        let mut pictures = 0;
        for link in text.split("](").skip(1) {
            let target = &link[..link.find(')').unwrap()];
            if target.ends_with(".png") {
                image::open(docs.join(target)).unwrap_or_else(|e| panic!("{target}: {e}"));
                pictures += 1;
            }
        }
        assert_eq!(pictures, CASES.len());
        check_numbers(&text, &results).unwrap();
        // The refused scene's error is quoted from the parser.
        assert!(
            text.contains("materials.shiny.shininess"),
            "no refusal quoted"
        );
        // Verdicts are computed: the synthetic rows rise past the budget, so some break.
        assert!(text.contains("breaks") && text.contains("holds"));

        // Negative controls: a row changed after the doc was written no longer matches, and a
        // run missing a case is refused rather than documented as empty.
        let mut tampered = results.clone();
        tampered.rows[3].flip_mean += 0.001;
        assert!(check_numbers(&text, &tampered).is_err());
        let mut dropped = results.clone();
        dropped.rows[5].max_abs = dropped.rows[5].max_abs.wrapping_add(1);
        assert!(check_numbers(&text, &dropped).is_err());
        let mut missing = results.clone();
        missing.rows.retain(|r| r.scene != "double-sided");
        let err = write_doc(&missing, &out, &doc, &images).unwrap_err();
        assert!(err.to_string().contains("double-sided"), "{err}");
        // A missing run image is an error naming it.
        std::fs::remove_file(out.join(&results.rows[0].image)).unwrap();
        let err = write_doc(&results, &out, &doc, &images).unwrap_err();
        assert!(
            format!("{err:#}").contains(&results.rows[0].image),
            "{err:#}"
        );
        let _ = std::fs::remove_dir_all(&out);
        let _ = std::fs::remove_dir_all(&docs);
    }

    #[test]
    fn every_stability_scene_belongs_to_one_case_and_the_suite() {
        let dir = source_root().join("lab/stability");
        let suite =
            std::fs::read_to_string(source_root().join("lab/suites/stability.json")).unwrap();
        let suite: serde_json::Value = serde_json::from_str(&suite).unwrap();
        let in_suite: Vec<String> = suite["scenes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["scene"].as_str().unwrap().to_string())
            .collect();
        let mut files = Vec::new();
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "json") {
                files.push(path.file_stem().unwrap().to_string_lossy().to_string());
            }
        }
        assert!(!files.is_empty());
        for name in &files {
            let owners = CASES
                .iter()
                .filter(|c| c.scenes.contains(&name.as_str()))
                .count();
            assert_eq!(owners, 1, "{name} belongs to {owners} cases");
            assert!(
                in_suite.contains(&format!("stability/{name}")),
                "{name} is not in the suite"
            );
            let text = std::fs::read_to_string(dir.join(format!("{name}.json"))).unwrap();
            crate::scene::parse_scene(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
        for case in CASES {
            for scene in case.scenes {
                assert!(
                    files.iter().any(|f| f == scene),
                    "{}: no {scene}.json",
                    case.id
                );
            }
            for name in case.refused {
                refusal(name).unwrap();
            }
        }
        // Negative control: a scene that parses is not a refusal.
        assert!(refusal("shininess-1").is_err());
    }

    #[test]
    fn every_quoted_test_and_bound_exists() {
        let tests = std::fs::read_to_string(source_root().join("tests/stability.rs")).unwrap();
        for case in CASES {
            for a in case.assertions {
                assert!(tests.contains(&format!("fn {}(", a.test)), "{}", a.test);
                for b in a.bounds {
                    let (value, measured) =
                        quote_const(&tests, b).unwrap_or_else(|| panic!("no const {b}"));
                    assert!(!value.is_empty() && measured.contains("measured"), "{b}");
                }
            }
        }
        // Negative control: a constant that is not there is not quoted.
        assert!(quote_const(&tests, "NO_SUCH_BOUND").is_none());
        assert_eq!(
            quote_const("const A: f64 = 0.5; // measured 0.4", "A"),
            Some(("0.5".into(), "measured 0.4".into()))
        );
    }
}
