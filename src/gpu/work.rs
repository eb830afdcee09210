//! The work a frame asks of the GPU, as a count that is the same on every run and machine
//! (docs/renderer.md#work-counts): per draw of the scene pass, the shader invocations of each
//! stage times the size of that stage, summed.
//!
//! - Invocations: the device's pipeline-statistics queries (vertex and fragment shader
//!   invocations, one query around each draw) where the adapter has them (lavapipe does), else
//!   the draw's coverage: an occlusion query's samples passed (divided by the samples per
//!   pixel) for the fragments, the vertices submitted (an indexed draw's index count) for the
//!   vertices. [`Work::source`] says which.
//! - A stage's size ([`stage_size`]): naga expressions and statements one invocation of the
//!   entry point executes, read from the specialised WGSL's naga module.
//!
//! The units of `vertex_work`, `fragment_work` and [`Work::work`]: naga expressions+statements
//! executed.

use std::collections::HashMap;

/// The invocations and sizes of a prepared scene's draws, and their products summed over the
/// draws (each draw runs one pipeline). `vs_size` and `fs_size` are the invocation-weighted
/// means of the draws' stage sizes, rounded (exact for a scene of one draw; with no invocation
/// at all, the plain mean over the draws), so `vertex_work` is `vertex_invocations × vs_size`
/// only up to that rounding: `vertex_work` and `fragment_work` are the exact sums.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct Work {
    pub vertex_invocations: u64,
    pub fragment_invocations: u64,
    /// Naga expressions+statements per vertex shader invocation.
    pub vs_size: u64,
    /// Naga expressions+statements per fragment shader invocation.
    pub fs_size: u64,
    /// Σ over draws of vertex invocations × that draw's vertex stage size.
    pub vertex_work: u64,
    /// Σ over draws of fragment invocations × that draw's fragment stage size.
    pub fragment_work: u64,
    /// Where the invocations come from: [`PIPELINE_STATISTICS`] or [`COVERAGE`].
    pub source: &'static str,
}

/// Invocations counted by the device's pipeline-statistics queries.
pub const PIPELINE_STATISTICS: &str = "pipeline-statistics";
/// Invocations from the rasterised coverage (occlusion queries) and the vertices submitted.
pub const COVERAGE: &str = "coverage";

impl Work {
    /// `vertex_work + fragment_work`, in naga expressions+statements executed.
    pub fn work(&self) -> u64 {
        self.vertex_work + self.fragment_work
    }

    /// Sums per-draw counts: `(vertex invocations, vs size, fragment invocations, fs size)`.
    pub fn of_draws(draws: &[(u64, u64, u64, u64)], source: &'static str) -> Self {
        let vertex_invocations = draws.iter().map(|d| d.0).sum();
        let fragment_invocations = draws.iter().map(|d| d.2).sum();
        let vertex_work = draws.iter().map(|d| d.0 * d.1).sum();
        let fragment_work = draws.iter().map(|d| d.2 * d.3).sum();
        let rounded = |sum: u64, n: u64| (sum + n / 2).checked_div(n);
        let mean = |work: u64, invocations: u64, size: fn(&(u64, u64, u64, u64)) -> u64| {
            rounded(work, invocations)
                .or_else(|| rounded(draws.iter().map(size).sum(), draws.len() as u64))
                .unwrap_or(0)
        };
        Self {
            vertex_invocations,
            fragment_invocations,
            vs_size: mean(vertex_work, vertex_invocations, |d| d.1),
            fs_size: mean(fragment_work, fragment_invocations, |d| d.3),
            vertex_work,
            fragment_work,
            source,
        }
    }
}

/// The size of one invocation of `entry` in `wgsl`: the naga expressions and statements it
/// executes. Walks the entry point's body and, at each call, the callee's (a function called
/// twice counts twice); a branch on a constant (the specialisation header's `const`s: `if
/// LIGHT_COUNT > 3u`, `if SHADING == SHADING_GOURAUD`) counts only the arm taken, a branch on a
/// run-time value both arms (what a SIMD lane may run); a loop's body counts once (the built-in
/// shader has no loop: its light sum is unrolled). Statements count one each, but for the
/// bookkeeping ones (`Emit`, a nested block, a constant branch); expressions count one each
/// where a statement evaluates them (naga's `Emit` ranges), so literals, constants, arguments
/// and variable references, which nothing evaluates, count nothing.
pub fn stage_size(wgsl: &str, entry: &str) -> Result<u64, String> {
    let module = naga::front::wgsl::parse_str(wgsl).map_err(|e| e.emit_to_string(wgsl))?;
    let entry_point = module
        .entry_points
        .iter()
        .find(|e| e.name == entry)
        .ok_or_else(|| format!("no entry point `{entry}`"))?;
    let mut sizer = Sizer {
        module: &module,
        sizes: HashMap::new(),
    };
    Ok(sizer.function(&entry_point.function))
}

/// [`stage_size`], remembered per source and entry point (the lab counts the same variants
/// again and again; parsing the shader is most of the cost).
pub fn stage_size_cached(wgsl: &str, entry: &str) -> Result<u64, String> {
    use std::hash::{Hash, Hasher};
    use std::sync::{Mutex, OnceLock};
    static SIZES: OnceLock<Mutex<HashMap<u64, u64>>> = OnceLock::new();
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (wgsl, entry).hash(&mut h);
    let key = h.finish();
    let sizes = SIZES.get_or_init(Default::default);
    if let Some(&size) = sizes.lock().map_err(|e| e.to_string())?.get(&key) {
        return Ok(size);
    }
    let size = stage_size(wgsl, entry)?;
    let mut sizes = sizes.lock().map_err(|e| e.to_string())?;
    if sizes.len() > 1024 {
        sizes.clear();
    }
    sizes.insert(key, size);
    Ok(size)
}

struct Sizer<'a> {
    module: &'a naga::Module,
    /// Each called function's size, once computed.
    sizes: HashMap<naga::Handle<naga::Function>, u64>,
}

impl Sizer<'_> {
    fn function(&mut self, function: &naga::Function) -> u64 {
        self.block(function, &function.body)
    }

    fn called(&mut self, handle: naga::Handle<naga::Function>) -> u64 {
        if let Some(&size) = self.sizes.get(&handle) {
            return size;
        }
        let module = self.module;
        let size = self.function(&module.functions[handle]);
        self.sizes.insert(handle, size);
        size
    }

    fn block(&mut self, function: &naga::Function, block: &naga::Block) -> u64 {
        use naga::Statement as S;
        let mut size = 0;
        for statement in block.iter() {
            size += match statement {
                S::Emit(range) => range.index_range().len() as u64,
                S::Block(inner) => self.block(function, inner),
                S::If {
                    condition,
                    accept,
                    reject,
                } => match self.constant(function, *condition) {
                    Some(Scalar::Bool(true)) => self.block(function, accept),
                    Some(Scalar::Bool(false)) => self.block(function, reject),
                    _ => 1 + self.block(function, accept) + self.block(function, reject),
                },
                S::Switch { selector, cases } => {
                    let value = self.constant(function, *selector);
                    let taken = value.and_then(|v| {
                        cases.iter().position(|c| match (c.value, v) {
                            (naga::SwitchValue::I32(a), Scalar::Int(b)) => i64::from(a) == b,
                            (naga::SwitchValue::U32(a), Scalar::Int(b)) => i64::from(a) == b,
                            _ => false,
                        })
                    });
                    let taken = taken.or_else(|| {
                        value.and_then(|_| {
                            cases
                                .iter()
                                .position(|c| c.value == naga::SwitchValue::Default)
                        })
                    });
                    match taken {
                        // The case taken and those it falls through to.
                        Some(first) => {
                            let mut sum = 0;
                            for case in &cases[first..] {
                                sum += self.block(function, &case.body);
                                if !case.fall_through {
                                    break;
                                }
                            }
                            sum
                        }
                        None => {
                            1 + cases
                                .iter()
                                .map(|c| self.block(function, &c.body))
                                .sum::<u64>()
                        }
                    }
                }
                S::Loop {
                    body, continuing, ..
                } => 1 + self.block(function, body) + self.block(function, continuing),
                S::Call { function: f, .. } => 1 + self.called(*f),
                _ => 1,
            };
        }
        size
    }

    /// The value of `expr` when it is a constant: a literal, or a named `const` (the
    /// specialisation header's) whose initialiser is one. Naga folds constant expressions
    /// (`LIGHT_COUNT > 3u`) into literals as it parses.
    fn constant(
        &self,
        function: &naga::Function,
        expr: naga::Handle<naga::Expression>,
    ) -> Option<Scalar> {
        let literal = |e: &naga::Expression| match e {
            naga::Expression::Literal(l) => Scalar::of(*l),
            _ => None,
        };
        match &function.expressions[expr] {
            naga::Expression::Constant(c) => {
                let init = self.module.constants[*c].init;
                literal(&self.module.global_expressions[init])
            }
            e => literal(e),
        }
    }
}

#[derive(Clone, Copy)]
enum Scalar {
    Bool(bool),
    Int(i64),
}

impl Scalar {
    fn of(literal: naga::Literal) -> Option<Self> {
        match literal {
            naga::Literal::Bool(b) => Some(Scalar::Bool(b)),
            naga::Literal::U32(v) => Some(Scalar::Int(i64::from(v))),
            naga::Literal::I32(v) => Some(Scalar::Int(i64::from(v))),
            _ => None,
        }
    }
}

#[cfg(not(target_arch = "wasm32"))]
mod native {
    use super::{stage_size_cached, Work, COVERAGE, PIPELINE_STATISTICS};
    use crate::gpu::native::{NativeRenderer, COLOR_FORMAT};
    use crate::gpu::renderer::{DrawQueries, GpuError, Prepared};

    impl NativeRenderer {
        /// Whether [`Self::work`] counts invocations with pipeline-statistics queries.
        pub fn has_pipeline_statistics(&self) -> bool {
            self.statistics
        }

        /// The work of drawing `prepared` ([`Work`]): its scene pass drawn once more, apart
        /// from the frames, with a query around each draw. Pipeline statistics where the
        /// device has them, else coverage ([`Self::work_from_coverage`]). A frame drawn
        /// without asking for this records no query and is not changed.
        pub fn work(&mut self, prepared: &Prepared) -> Result<Work, GpuError> {
            self.counted(prepared, self.statistics)
        }

        /// [`Self::work`] from the coverage, whatever the device has: fragment invocations are
        /// the samples an occlusion query counts passing the depth test, divided by the
        /// samples per pixel (exact single-sampled; an approximation with MSAA, where an edge
        /// pixel covered by some samples shades once), vertex invocations the vertices
        /// submitted (an indexed draw's index count, shared vertices counted at each use).
        pub fn work_from_coverage(&mut self, prepared: &Prepared) -> Result<Work, GpuError> {
            self.counted(prepared, false)
        }

        fn counted(&mut self, prepared: &Prepared, statistics: bool) -> Result<Work, GpuError> {
            let stages = prepared.stages();
            let mut sizes = Vec::with_capacity(stages.len());
            for s in &stages {
                let size = |entry| stage_size_cached(&s.wgsl, entry).map_err(GpuError::Wgpu);
                sizes.push((size(s.vertex_entry)?, size(s.fragment_entry)?));
            }
            let counts = if stages.is_empty() {
                Vec::new()
            } else {
                self.query(prepared, stages.len() as u32, statistics)?
            };
            let samples = u64::from(prepared.samples().max(1));
            let draws: Vec<_> = stages
                .iter()
                .zip(&sizes)
                .zip(&counts)
                .map(|((s, &(vs, fs)), c)| {
                    if statistics {
                        (c[0], vs, c[1], fs)
                    } else {
                        (s.vertices, vs, c[0].div_ceil(samples), fs)
                    }
                })
                .collect();
            let source = if statistics {
                PIPELINE_STATISTICS
            } else {
                COVERAGE
            };
            Ok(Work::of_draws(&draws, source))
        }

        /// Draws `prepared` with `count` queries (one per draw) and reads them back: per draw,
        /// `[vertex, fragment]` shader invocations (statistics) or `[samples passed]`.
        fn query(
            &mut self,
            prepared: &Prepared,
            count: u32,
            statistics: bool,
        ) -> Result<Vec<Vec<u64>>, GpuError> {
            let (w, h) = prepared.size();
            self.ensure_target(w, h, COLOR_FORMAT);
            let Some(target) = self.target_texture() else {
                return Err(GpuError::Wgpu("no render target".into()));
            };
            let view = target.create_view(&Default::default());
            let device = &self.device;
            let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
            let (ty, per_query) = if statistics {
                let types = wgpu::PipelineStatisticsTypes::VERTEX_SHADER_INVOCATIONS
                    | wgpu::PipelineStatisticsTypes::FRAGMENT_SHADER_INVOCATIONS;
                (wgpu::QueryType::PipelineStatistics(types), 2)
            } else {
                (wgpu::QueryType::Occlusion, 1)
            };
            let set = device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("shadelab work"),
                ty,
                count,
            });
            let bytes = u64::from(count) * per_query as u64 * 8;
            let buffer = |usage, label| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: bytes,
                    usage,
                    mapped_at_creation: false,
                })
            };
            let resolve = buffer(
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                "shadelab work queries",
            );
            let readback = buffer(
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                "shadelab work readback",
            );
            let mut encoder = device.create_command_encoder(&Default::default());
            let queries = if statistics {
                DrawQueries::Statistics(&set)
            } else {
                DrawQueries::Occlusion(&set)
            };
            prepared.record_queried(&mut encoder, &view, Some(queries));
            encoder.resolve_query_set(&set, 0..count, &resolve, 0);
            encoder.copy_buffer_to_buffer(&resolve, 0, &readback, 0, bytes);
            self.queue.submit([encoder.finish()]);
            if let Some(err) = pollster::block_on(scope.pop()) {
                return Err(GpuError::Wgpu(err.to_string()));
            }
            let slice = readback.slice(..);
            let (tx, rx) = std::sync::mpsc::channel();
            slice.map_async(wgpu::MapMode::Read, move |r| {
                let _ = tx.send(r);
            });
            let fail = |e: String| GpuError::Readback(e);
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| fail(e.to_string()))?;
            rx.recv()
                .map_err(|e| fail(e.to_string()))?
                .map_err(|e| fail(e.to_string()))?;
            let values: Vec<u64> = {
                let data = slice.get_mapped_range().map_err(|e| fail(e.to_string()))?;
                data.chunks_exact(8)
                    .map(|b| u64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
                    .collect()
            };
            readback.unmap();
            Ok(values.chunks(per_query).map(<[u64]>::to_vec).collect())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_branches_count_the_arm_taken_and_calls_count_at_each_call() {
        let src = |k: u32| {
            format!(
                "const K: u32 = {k}u;\n\
                 fn f(x: f32) -> f32 {{ return x * 2.0 + 1.0; }}\n\
                 @fragment fn main(@location(0) x: f32) -> @location(0) vec4<f32> {{\n\
                     var y = x;\n\
                     if K > 0u {{ y = f(y); }}\n\
                     if K > 1u {{ y = f(y); }}\n\
                     if x > 0.5 {{ y = y + 1.0; }}\n\
                     return vec4<f32>(y);\n\
                 }}\n"
            )
        };
        let size = |k| stage_size(&src(k), "main").unwrap();
        // Each call of f adds the same amount; the run-time branch counts always.
        assert!(size(0) < size(1));
        assert_eq!(size(2) - size(1), size(1) - size(0));
        assert_eq!(size(1), size(1), "deterministic");
        assert!(stage_size(&src(1), "nope").is_err());
    }

    #[test]
    fn sums_over_draws_and_weights_the_sizes_by_invocations() {
        let w = Work::of_draws(&[(6, 10, 100, 50), (3, 40, 300, 10)], COVERAGE);
        assert_eq!(w.vertex_work, 60 + 120);
        assert_eq!(w.fragment_work, 5000 + 3000);
        assert_eq!((w.vs_size, w.fs_size), (20, 20));
        assert_eq!(w.work(), 180 + 8000);
        assert_eq!(Work::of_draws(&[], COVERAGE).vs_size, 0);
    }
}
