//! GPU timestamps around the scene pass, for the browser and the native renderer alike: two
//! empty compute passes, one writing a timestamp at its beginning before the scene, one at its
//! end after it (timestamps are written only through pass descriptors, and the shared renderer
//! records its own pass), resolved into a small buffer the caller maps after the submission —
//! synchronously natively, asynchronously in the browser.

pub struct GpuTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    period_ns: f64,
}

impl GpuTimer {
    /// Needs a device created with `Features::TIMESTAMP_QUERY`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Self {
        let buffer = |usage, label| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: 16,
                usage,
                mapped_at_creation: false,
            })
        };
        Self {
            queries: device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("shadelab frame time"),
                ty: wgpu::QueryType::Timestamp,
                count: 2,
            }),
            resolve: buffer(
                wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                "shadelab timestamps",
            ),
            readback: buffer(
                wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                "shadelab timestamps readback",
            ),
            period_ns: f64::from(queue.get_timestamp_period()),
        }
    }

    /// Writes timestamp 0 (`end` false, before the scene pass) or 1 (`end` true, after it).
    pub fn mark(&self, encoder: &mut wgpu::CommandEncoder, end: bool) {
        encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("shadelab timestamp"),
            timestamp_writes: Some(wgpu::ComputePassTimestampWrites {
                query_set: &self.queries,
                beginning_of_pass_write_index: (!end).then_some(0),
                end_of_pass_write_index: end.then_some(1),
            }),
        });
    }

    /// Copies the two timestamps into the readback buffer (after the second mark).
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.queries, 0..2, &self.resolve, 0);
        encoder.copy_buffer_to_buffer(&self.resolve, 0, &self.readback, 0, 16);
    }

    /// The buffer to map once the submission is done (16 bytes: two u64 ticks).
    pub fn readback(&self) -> &wgpu::Buffer {
        &self.readback
    }

    pub fn period_ns(&self) -> f64 {
        self.period_ns
    }

    /// The time between the marks, ms, from the mapped readback bytes; `None` when the
    /// timestamps were not written (a zero, reversed or absurd span): no number rather than a
    /// wrong one.
    pub fn span_ms(data: &[u8], period_ns: f64) -> Option<f64> {
        let tick = |i: usize| -> Option<u64> {
            let bytes: [u8; 8] = data.get(i * 8..i * 8 + 8)?.try_into().ok()?;
            Some(u64::from_le_bytes(bytes))
        };
        let ticks = tick(1)?.checked_sub(tick(0)?)?;
        let ms = ticks as f64 * period_ns / 1e6;
        (ms > 0.0 && ms < 60_000.0).then_some(ms)
    }
}

#[cfg(test)]
mod tests {
    use super::GpuTimer;

    #[test]
    fn a_span_is_read_from_two_ticks_and_nonsense_is_none() {
        let bytes = |a: u64, b: u64| [a.to_le_bytes(), b.to_le_bytes()].concat();
        // 2.5 million ticks of 1 ns: 2.5 ms.
        assert_eq!(GpuTimer::span_ms(&bytes(1_000, 2_501_000), 1.0), Some(2.5));
        assert_eq!(GpuTimer::span_ms(&bytes(5, 5), 1.0), None, "not written");
        assert_eq!(GpuTimer::span_ms(&bytes(9, 5), 1.0), None, "reversed");
        assert_eq!(GpuTimer::span_ms(&bytes(0, u64::MAX), 1.0), None, "absurd");
        assert_eq!(GpuTimer::span_ms(&[0; 8], 1.0), None, "short");
    }
}
