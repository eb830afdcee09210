//! The lab: speed against accuracy. `shadelab lab` draws each scene of a suite every way the
//! suite asks (shading method × tessellation × specular model × MSAA × map choice), times each
//! configuration on the adapter (each scene's configurations interleaved, with 95 % intervals) and measures its error against the f64 ground
//! truth, then writes the rows, the charts (error against time, the Pareto front, the error
//! budget), an offline report and the bounds the suite states. `"auto"` (`crate::auto`) is the
//! model fitted to these measurements ([`auto_fit`]) that picks the cheapest configuration
//! within a budget; it lives below the renderers, since the browser needs it too.
//!
//! See `docs/lab.md`.

pub mod auto_fit;
pub mod chart;
pub mod docs;
pub mod load;
pub mod measure;
pub mod regret;
pub mod report;
pub mod results;
pub mod run;
pub mod stability;
pub mod suite;

pub use native::*;

mod native {
    use super::results::LabResults;
    use std::path::{Path, PathBuf};

    /// Writes a run's outputs into `out`: `results.csv`, `results.json`, `charts/*.png` (with
    /// their `.json` sidecars) and `report.html`. Returns what it wrote, relative to `out`.
    pub fn write_outputs(out: &Path, results: &LabResults) -> anyhow::Result<Vec<String>> {
        use anyhow::Context;
        super::run::write_tables(out, results)?;
        let mut written = vec!["results.csv".to_string(), "results.json".to_string()];
        let charts = super::chart::write_charts(out, results)?;
        let report = super::report::write_report(out, results, &charts)
            .with_context(|| format!("writing {}", out.join("report.html").display()))?;
        for path in charts.iter().chain([&report]) {
            let rel = path.strip_prefix(out).unwrap_or(path);
            written.push(rel.to_string_lossy().replace('\\', "/"));
        }
        Ok(written)
    }

    /// Fits auto's model on the run's rows and writes `lab/auto-model.json` in `checkout` (the
    /// binary embeds the model it was built with: rebuild to use the new one).
    pub fn write_refit(results: &LabResults, checkout: &Path) -> anyhow::Result<PathBuf> {
        let mut model = super::auto_fit::fit(&results.rows);
        model.description = format!(
            "fitted by `{}` (suite {}, {} rows, adapter {})",
            results.command,
            results.suite,
            results.rows.len(),
            results.adapter
        );
        let path = super::suite::lab_dir(checkout).join("auto-model.json");
        super::auto_fit::write_model(&model, &path)?;
        Ok(path)
    }

    /// Regenerates, in the checkout `checkout` (the paths the command line gives; nothing is
    /// looked for elsewhere), the documents made from this run: the README's lab section, or
    /// for the stability suite `docs/stability.md` and its pictures (quoting the bounds of the
    /// checkout's `tests/it/stability.rs`).
    pub fn write_docs(
        out: &Path,
        results: &LabResults,
        checkout: &Path,
    ) -> anyhow::Result<Vec<PathBuf>> {
        if results.suite == "stability" {
            let (doc, images) = (
                checkout.join("docs/stability.md"),
                checkout.join("docs/images/stability"),
            );
            super::stability::write_doc(
                results,
                out,
                &super::stability::Sources::in_checkout(checkout)?,
                &doc,
                &images,
            )?;
            return Ok(vec![doc, images]);
        }
        super::docs::write_readme(checkout, out, results)
    }
}
