//! Criterion benchmarks: the trilinear sampler (samples/s) and whole frames (rays/s) over the
//! acceleration matrix.
//!
//! `cargo bench -p voxcast` — throughput is reported per sample or per ray;
//! `cargo bench -p voxcast -- 'ml128_256x256/dvr/'` runs one row of the matrix.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use std::hint::black_box;

use voxcast::camera::{Camera, Orbit};
use voxcast::phantom::Phantom;
use voxcast::render::{render, Connectivity, Mode, RenderSettings, Traversal};
use voxcast::sample::{Sampler, Trilinear, VoxelGrid};
use voxcast::shade::BlinnPhong;
use voxcast::{TransferFunction, VoxelData, VoxelType};

fn sampler(c: &mut Criterion) {
    let volume = Phantom::MarschnerLobb.generate(128, VoxelType::U8).unwrap();
    let VoxelData::U8(data) = volume.data() else { unreachable!() };
    let s = Trilinear(VoxelGrid::new(data, volume.geometry()));
    // A fixed walk through the volume, like a ray's samples.
    let points: Vec<Vec3> = (0..4096)
        .map(|i| Vec3::new(3.0 + 0.29 * i as f32 % 120.0, 60.5, 1.0 + 0.031 * i as f32))
        .collect();
    let mut group = c.benchmark_group("sampler");
    group.throughput(Throughput::Elements(points.len() as u64));
    group.bench_function("trilinear_value_u8", |b| {
        b.iter(|| points.iter().map(|p| s.value(black_box(*p))).sum::<f32>())
    });
    group.bench_function("central_difference_gradient_u8", |b| {
        b.iter(|| points.iter().map(|p| s.axis_gradient(black_box(*p)).x).sum::<f32>())
    });
    group.finish();
}

/// The TF for Marschner–Lobb: visible only between 90 and 170.
fn ml_tf(range: &voxcast::volume::ValueRange) -> TransferFunction {
    let text = include_str!("../../../examples/tf/marschner-lobb.json");
    TransferFunction::from_json_str(text, range).unwrap()
}

/// The acceleration matrix on a fixed volume and view: traversal × empty-space skipping ×
/// early ray termination × mode, and for uniform DVR ray packets on or off. Names read
/// `mode/traversal/skip-on|off/ert-on|off[/packets-on|off]`; throughput is rays (pixels)
/// per second.
fn frames(c: &mut Criterion) {
    let volume = Phantom::MarschnerLobb.generate(128, VoxelType::U8).unwrap();
    let orbit = Orbit { azimuth: 30.0, elevation: 20.0, ..Orbit::default() };
    let camera = Camera::orbit(volume.geometry(), &orbit, 256, 256).unwrap();
    let range = volume.value_range();
    let dvr_tf = ml_tf(&range);
    let mip_tf = TransferFunction::grey_ramp(range.min, range.max);
    let mut group = c.benchmark_group("ml128_256x256");
    group.sample_size(10);
    group.throughput(Throughput::Elements((camera.width() * camera.height()) as u64));
    let modes = [
        ("dvr", Mode::default(), None, &dvr_tf),
        ("dvr_shaded", Mode::default(), Some(BlinnPhong::default()), &dvr_tf),
        ("mip", Mode::Mip, None, &mip_tf),
    ];
    let traversals = [
        ("uniform", Traversal::Uniform),
        ("dda", Traversal::Dda),
        ("template", Traversal::Template(Connectivity::TwentySix)),
    ];
    for (name, mode, shading, tf) in modes {
        for (traversal_name, traversal) in traversals {
            for skip in [true, false] {
                for ert in [true, false] {
                    // Skipping is implemented for uniform traversal; ERT only matters for DVR.
                    if (skip && traversal != Traversal::Uniform) || (!ert && mode == Mode::Mip) {
                        continue;
                    }
                    // Ray packets apply to uniform DVR.
                    let packet_axis = traversal == Traversal::Uniform && mode == Mode::default();
                    let packets: &[bool] = if packet_axis { &[true, false] } else { &[false] };
                    for &ray_packets in packets {
                        let settings = RenderSettings {
                            mode: mode.clone(),
                            shading,
                            early_ray_termination: if ert { 0.99 } else { 1.0 },
                            ..RenderSettings::default()
                        }
                        .with_ray_casting(|r| {
                            r.traversal = traversal;
                            r.empty_space_skipping = skip;
                            r.ray_packets = ray_packets;
                        });
                        let on_off = |b: bool| if b { "on" } else { "off" };
                        let mut id = format!(
                            "{name}/{traversal_name}/skip-{}/ert-{}",
                            on_off(skip),
                            on_off(ert)
                        );
                        if packet_axis {
                            id += &format!("/packets-{}", on_off(ray_packets));
                        }
                        group.bench_with_input(
                            BenchmarkId::from_parameter(id),
                            &settings,
                            |b, s| b.iter(|| render(&volume, &camera, tf, s).unwrap()),
                        );
                    }
                }
            }
        }
    }
    group.finish();
}

criterion_group!(benches, sampler, frames);
criterion_main!(benches);
