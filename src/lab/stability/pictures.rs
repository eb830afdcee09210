//! The stability document's pictures: per case one strip, a line per scene of the ground truth,
//! each method's frame and each method's error heatmap, copied from the run's images.

use super::config_label;
use crate::lab::results::{method_name, LabResults, Row};
use anyhow::Context;
use image::RgbaImage;
use std::collections::BTreeMap;
use std::path::Path;

/// The ground truth image the run wrote for each row: `images/SCENE-GGG-truth.png`, where GGG
/// counts the run's reference groups (one per scene, specular model, MSAA and variant), whose
/// rows the runner writes consecutively and in that order.
pub(super) fn truth_images(results: &LabResults) -> Vec<String> {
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
pub(super) fn compose_strip(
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
pub(super) fn relative(path: &Path, base: &Path) -> String {
    path.strip_prefix(base)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}
