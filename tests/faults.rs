//! Injected Vulkan faults, in the way SQLite's tests fail each allocation in turn: every
//! fallible call that preparing, drawing and a pipelined sequence make is failed once, in
//! turn, and each time the error must name that call, nothing may panic, and once all is
//! dropped the validation layer must have reported nothing (no leak, no misuse on the error
//! path). The CLI's sweep, with renderer creation included, is in tests/cli.rs.

mod common;

use std::collections::BTreeMap;

use ashade::scene::Light;
use ashade::shading::Preset;
use ashade::vk::{faults, process_validation_messages};
use ashade::{Error, Renderer, RendererDesc, Scene};
use common::assert_clean;
use glam::DVec3;

/// Prepare, draw, update and draw, a pipelined sequence, and a second scene in another
/// output format: a texture and its sampler, silhouettes, 4× MSAA, two lights. Returns every
/// frame's bytes.
fn scenario(r: &mut Renderer) -> ashade::Result<Vec<Vec<u8>>> {
    let mut out = Vec::new();
    let mut s = Scene::lecture_sphere(12)?;
    s.size = (48, 40);
    s.samples = 4;
    s.set_preset(Preset::Textured);
    s.set_silhouettes(Some(Default::default()));
    s.lights.push(Light::Point {
        position: DVec3::new(-2.0, 1.0, 2.0),
        color: [0.3; 3],
        falloff: ashade::scene::Falloff::None,
    });
    let mut p = r.prepare(&s)?;
    out.push(r.draw(&p)?.rgba);
    let mut moved = s.clone();
    moved.camera = s.camera.orbit(1, 8);
    r.update(&mut p, &moved)?;
    out.push(r.draw(&p)?.rgba);
    r.render_sequence(
        &mut p,
        4,
        &mut |k| {
            let mut f = s.clone();
            f.camera = s.camera.orbit(k as u32, 4);
            Ok(f)
        },
        &mut |_, frame| {
            out.push(frame.rgba);
            Ok(())
        },
    )?;
    drop(p);
    let mut other = Scene::lecture_sphere(8)?;
    other.size = (32, 32);
    other.output = ashade::scene::OutputFormat::Float;
    other.set_preset(Preset::Flat);
    out.push(r.render(&other)?.rgba);
    Ok(out)
}

/// Creates a renderer with validation on and runs the scenario: both under the armed fault.
/// Returns the renderer too when it came to be, to check its log once it is dropped.
fn run() -> (ashade::Result<Vec<Vec<u8>>>, Option<Renderer>) {
    let desc = RendererDesc {
        device: RendererDesc::from_env().device,
        validation: true,
    };
    match Renderer::new(&desc) {
        Err(e) => (Err(e), None),
        Ok(mut r) => (scenario(&mut r), Some(r)),
    }
}

#[test]
fn every_fallible_call_failed_in_turn_is_reported_and_released() {
    faults::enable();
    faults::arm(0);
    let (want, r) = run();
    let total = faults::disarm().calls;
    let want = want.unwrap_or_else(|e| panic!("no renderer for the test: {e} (run `make test`)"));
    assert_eq!(want.len(), 7);
    assert_clean(r.unwrap());
    assert!(
        total > 20,
        "only {total} hooked calls: are the hooks in the device's table?"
    );

    let (mut sites, mut recovered): (BTreeMap<&str, u64>, BTreeMap<&str, u64>) = Default::default();
    for k in 1..=total {
        let messages = process_validation_messages();
        faults::arm(k);
        let (result, r) = run();
        let report = faults::disarm();
        let failed = report
            .failed
            .unwrap_or_else(|| panic!("call {k} of {total} was never reached: the scenario is not deterministic"));
        println!("call {k}: {failed}");
        match result {
            Err(Error::Vulkan { call, .. }) => assert_eq!(call, failed, "call {k}: the error names another call"),
            Err(e) => panic!("call {k} ({failed}): not a Vulkan error: {e}"),
            // The one failure handled by design: gpu-allocator, refused (or unable to map) a
            // block of host-visible device-local memory (CpuToGpu), takes plain
            // host-visible memory. Then every frame must still be what the unfaulted run gave.
            Ok(frames) => {
                assert!(
                    ["vkAllocateMemory", "vkMapMemory"].contains(&failed),
                    "call {k} ({failed}) failed, yet the scenario succeeded"
                );
                assert!(
                    frames == want,
                    "call {k}: recovered from {failed}, but the frames differ"
                );
                *recovered.entry(failed).or_default() += 1;
            }
        }
        if let Some(r) = r {
            assert_clean(r);
        }
        // Also what no renderer's log could hold: messages from a renderer that failed to
        // come to be.
        assert_eq!(
            process_validation_messages(),
            messages,
            "call {k} ({failed}): validation messages"
        );
        *sites.entry(failed).or_default() += 1;
    }
    println!("{total} hooked calls failed in turn, each reported or recovered from, and released");
    println!("by entry point: {sites:?}; recovered with the same frames: {recovered:?}");
    let missing: Vec<_> = faults::HOOKED.iter().filter(|h| !sites.contains_key(**h)).collect();
    assert!(
        missing.is_empty(),
        "hooked entry points the scenario never calls: {missing:?}"
    );
}
