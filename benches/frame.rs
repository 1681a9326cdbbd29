//! Criterion benchmarks: frame time per mode on the canonical scene, scaling in triangles and
//! in pixels, and upload and readback on their own. One renderer (validation off) serves all;
//! each measurement is the submit-to-fence time of the frame, the same figure `ashade bench`
//! reports. Run with `make bench` (or `cargo bench`).

use std::time::Duration;

use ashade::shading::Preset;
use ashade::{DrawOptions, Renderer, RendererDesc, Scene};
use criterion::{BenchmarkId, Criterion, Throughput};

fn frames(r: &mut Renderer, p: &ashade::Prepared, iters: u64, options: DrawOptions) -> Duration {
    let mut total = Duration::ZERO;
    for _ in 0..iters {
        match r.draw_with(p, options) {
            Ok(f) => total += f.gpu_wall,
            Err(e) => panic!("frame failed: {e}"),
        }
    }
    total
}

fn scene(preset: Preset, stacks: u32, size: (u32, u32)) -> Scene {
    let mut s = Scene::lecture_sphere(stacks).unwrap_or_else(|e| panic!("{e}"));
    s.size = size;
    s.set_preset(preset);
    s
}

fn per_preset(c: &mut Criterion, r: &mut Renderer) {
    let mut g = c.benchmark_group("canonical-512");
    let base = r.prepare(&scene(Preset::Flat, 64, (512, 512))).unwrap();
    // The fixed cost every frame pays: clear, copy, readback.
    g.bench_function("clear-only", |b| {
        b.iter_custom(|n| {
            frames(
                r,
                &base,
                n,
                DrawOptions {
                    clear_only: true,
                    ..Default::default()
                },
            )
        })
    });
    for preset in Preset::ALL {
        let p = r.prepare(&scene(preset, 64, (512, 512))).unwrap();
        g.throughput(Throughput::Elements(p.triangles() as u64));
        g.bench_function(preset.name(), |b| {
            b.iter_custom(|n| frames(r, &p, n, DrawOptions::default()))
        });
    }
    g.finish();
}

fn triangles(c: &mut Criterion, r: &mut Renderer) {
    let mut g = c.benchmark_group("triangles-phong-1080p");
    g.sample_size(10);
    // 4·s·(s−1) triangles: about 10k, 100k, 1M, 4M.
    for stacks in [50u32, 160, 500, 1000] {
        let p = r.prepare(&scene(Preset::Phong, stacks, (1920, 1080))).unwrap();
        g.throughput(Throughput::Elements(p.triangles() as u64));
        g.bench_with_input(BenchmarkId::from_parameter(p.triangles()), &p, |b, p| {
            b.iter_custom(|n| frames(r, p, n, DrawOptions::default()))
        });
    }
    g.finish();
}

fn pixels(c: &mut Criterion, r: &mut Renderer) {
    let mut g = c.benchmark_group("pixels-phong-64-stacks");
    g.sample_size(10);
    for side in [256u32, 512, 1024, 2048, 4096] {
        let p = r.prepare(&scene(Preset::Phong, 64, (side, side))).unwrap();
        g.throughput(Throughput::Elements(side as u64 * side as u64));
        g.bench_with_input(BenchmarkId::from_parameter(format!("{side}x{side}")), &p, |b, p| {
            b.iter_custom(|n| frames(r, p, n, DrawOptions::default()))
        });
    }
    g.finish();
}

fn transfers(c: &mut Criterion, r: &mut Renderer) {
    let mut g = c.benchmark_group("transfer");
    g.sample_size(10);
    // Upload: preparing a 1M-triangle sphere (vertex and index buffers; pipelines exist).
    let big = scene(Preset::Phong, 500, (512, 512));
    let _ = r.prepare(&big).unwrap();
    g.throughput(Throughput::Elements(big.triangle_count() as u64));
    g.bench_function("upload-1M-triangles", |b| b.iter(|| r.prepare(&big).unwrap()));
    // Readback: the clear-only frame at 4096², dominated by the copy to host memory.
    let p = r.prepare(&scene(Preset::Flat, 4, (4096, 4096))).unwrap();
    g.throughput(Throughput::Elements(4096 * 4096));
    g.bench_function("readback-4096x4096", |b| {
        b.iter_custom(|n| {
            frames(
                r,
                &p,
                n,
                DrawOptions {
                    clear_only: true,
                    ..Default::default()
                },
            )
        })
    });
    g.finish();
}

fn main() {
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(3));
    let mut r = Renderer::new(&RendererDesc::default()).unwrap_or_else(|e| panic!("no Vulkan device: {e}"));
    per_preset(&mut c, &mut r);
    triangles(&mut c, &mut r);
    pixels(&mut c, &mut r);
    transfers(&mut c, &mut r);
    c.final_summary();
}
