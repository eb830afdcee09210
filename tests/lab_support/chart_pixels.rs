//! Pixel checks of the lab's drawn charts, for tests only: a chart's markers against the
//! markers it was drawn from (`check_markers`), a written chart against its sidecar
//! (`check_chart_file`), and `close` colours. Compiled into the library's unit tests
//! (`src/lab/chart/tests.rs` names this file by `#[path]`) and, as `lab_support::chart_pixels`, into the
//! integration tests that check charts (`tests/it/lab.rs`, `tests/it/lab_chart.rs`); the module that holds it imports
//! `Chart`, `Marker`, `Shading`, `method_colour`, `method_name`, `BACKGROUND` and
//! `MARKER_RADIUS` for it (from `crate::` in the library, from `shadelab::` in a test crate).
#![allow(dead_code)]

use super::{method_colour, method_name, Chart, Marker, Shading, BACKGROUND, MARKER_RADIUS};
use std::path::Path;

/// Checks a drawn error/time chart against the markers it was drawn from, from its pixels: as
/// many centres as markers, each inside the plot, and the PNG's pixel there the method's colour
/// (where a later marker lies within two radii and may cover it: anything but background).
pub fn check_markers(chart: &Chart, markers: &[Marker]) -> Result<(), String> {
    if chart.marker_centres.len() != markers.len() {
        return Err(format!(
            "{} marker centres for {} markers",
            chart.marker_centres.len(),
            markers.len()
        ));
    }
    let image = decode_sized(&chart.png, chart.width, chart.height)?;
    for (i, (m, &c)) in markers.iter().zip(&chart.marker_centres).enumerate() {
        if !chart.plot.contains(c) {
            return Err(format!(
                "marker {i} ({}) at {c:?} is outside the plot",
                m.label
            ));
        }
    }
    let colours: Vec<[u8; 3]> = markers.iter().map(|m| method_colour(m.method)).collect();
    check_pixels(&image, &chart.marker_centres, &colours)
}

/// Checks a written error/time chart from its files: `name.png` decodes at the size its
/// `name.json` sidecar states, and at each of the sidecar's markers the pixel is its method's
/// colour (as [`check_markers`]). Returns the markers' rows, in order.
pub fn check_chart_file(png: &Path) -> Result<Vec<usize>, String> {
    let json = png.with_extension("json");
    let read = |p: &Path| std::fs::read(p).map_err(|e| format!("{}: {e}", p.display()));
    let sidecar: serde_json::Value =
        serde_json::from_slice(&read(&json)?).map_err(|e| format!("{}: {e}", json.display()))?;
    let size = |k: &str| {
        sidecar[k]
            .as_u64()
            .and_then(|v| u32::try_from(v).ok())
            .ok_or(format!("{}: no {k}", json.display()))
    };
    let image = decode_sized(&read(png)?, size("width")?, size("height")?)?;
    let markers = sidecar["markers"]
        .as_array()
        .ok_or(format!("{}: no markers", json.display()))?;
    let mut rows = Vec::new();
    let mut centres = Vec::new();
    let mut colours = Vec::new();
    for (i, m) in markers.iter().enumerate() {
        let bad = || format!("{}: markers[{i}] is malformed: {m}", json.display());
        let method = Shading::ALL
            .into_iter()
            .find(|&s| m["method"] == method_name(s))
            .ok_or_else(bad)?;
        let (x, y) = (
            m["x"].as_f64().ok_or_else(bad)?,
            m["y"].as_f64().ok_or_else(bad)?,
        );
        rows.push(m["row"].as_u64().ok_or_else(bad)? as usize);
        centres.push((x as f32, y as f32));
        colours.push(method_colour(method));
    }
    check_pixels(&image, &centres, &colours).map_err(|e| format!("{}: {e}", png.display()))?;
    Ok(rows)
}

fn decode_sized(png: &[u8], width: u32, height: u32) -> Result<image::RgbImage, String> {
    let image = image::load_from_memory(png)
        .map_err(|e| format!("the PNG does not decode: {e}"))?
        .to_rgb8();
    if (image.width(), image.height()) != (width, height) {
        return Err(format!(
            "the PNG is {}×{}, the chart says {width}×{height}",
            image.width(),
            image.height()
        ));
    }
    Ok(image)
}

/// At each centre the pixel is its colour, or, where a later marker lies within two radii and
/// may cover it, anything but background.
fn check_pixels(
    image: &image::RgbImage,
    centres: &[(f32, f32)],
    colours: &[[u8; 3]],
) -> Result<(), String> {
    for (i, (&c, &colour)) in centres.iter().zip(colours).enumerate() {
        if !(c.0 >= 0.0
            && c.1 >= 0.0
            && (c.0 as u32) < image.width()
            && (c.1 as u32) < image.height())
        {
            return Err(format!("marker {i} at {c:?} is outside the image"));
        }
        let px = image.get_pixel(c.0 as u32, c.1 as u32).0;
        let covered = centres[i + 1..]
            .iter()
            .any(|&d| (d.0 - c.0).hypot(d.1 - c.1) < 2.0 * MARKER_RADIUS + 2.0);
        let ok = if covered {
            px != BACKGROUND
        } else {
            close(px, colour)
        };
        if !ok {
            return Err(format!(
                "marker {i} at {c:?}: the pixel is {px:?}, not {colour:?}"
            ));
        }
    }
    Ok(())
}

/// Two colours the same within PNG rounding.
pub fn close(a: [u8; 3], b: [u8; 3]) -> bool {
    a.iter().zip(&b).all(|(x, y)| x.abs_diff(*y) <= 3)
}
