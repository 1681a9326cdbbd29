//! A shadowed frame's light views on the GPU: the uniform block the mesh shaders read
//! (`ShadowViews` in shaders/common.glsl) and each view's tile and caster matrices, from the
//! views `Shadows::views` derives for the frame's scene.

use ash::vk;
use bytemuck::{Pod, Zeroable};
use glam::DMat4;

use crate::scene::{Scene, MAX_LIGHTS};

/// The most light views a frame has: six for each of the lights.
pub(super) const MAX_VIEWS: usize = 6 * MAX_LIGHTS;

/// Mirrors `ShadowViews` in shaders/common.glsl (std140).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct ShadowUniforms {
    matrix: [[f32; 16]; MAX_VIEWS],
    tile: [[f32; 4]; MAX_VIEWS],
    views: [[i32; 4]; MAX_LIGHTS],
    texel: [f32; 4],
}

/// One frame's shadow pass: per view its tile in the atlas and its world → clip matrix.
pub(super) struct ShadowFrame {
    pub(super) uniforms: ShadowUniforms,
    pub(super) views: Vec<(vk::Rect2D, DMat4)>,
}

/// Bytes of the light views' uniform block.
pub(super) const BLOCK: u64 = std::mem::size_of::<ShadowUniforms>() as u64;

/// The light views of `scene` laid out in a `grid` of tiles (across, down), as its plan
/// tiles them; `None` where the scene's lights no longer give the `planned` number of views.
pub(super) fn frame(grid: (u32, u32), planned: usize, scene: &Scene) -> Option<ShadowFrame> {
    let settings = scene.shadows?;
    let views = settings.views(scene);
    if views.len() != planned || views.len() > MAX_VIEWS {
        return None;
    }
    let (across, down) = grid;
    let res = settings.resolution;
    let (w, h) = (across * res, down * res);
    let mut u = ShadowUniforms::zeroed();
    // z: the receivers' slope bias (1: their own slope; 0 where a test breaks it on purpose).
    u.texel = [
        1.0 / w as f32,
        1.0 / h as f32,
        super::program::fault("shadow-bias"),
        0.0,
    ];
    // Camera-relative in f64, as the fragments' positions are, then f32.
    let from_eye = DMat4::from_translation(scene.camera.eye);
    let mut out = Vec::with_capacity(views.len());
    // 0 but where a test breaks the lookups on purpose (`ASHADE_FAULT=shading-shadow-shift-xF`).
    let shift = super::program::fault_set("shadow-shift").map_or(0.0, |t| 2.0 * t as f64 / res as f64);
    let shifted = DMat4::from_translation(glam::DVec3::new(shift, 0.0, 0.0));
    for (j, v) in views.iter().enumerate() {
        let (col, row) = (j as u32 % across, j as u32 / across);
        u.matrix[j] = (shifted * v.view_proj * from_eye).as_mat4().to_cols_array();
        u.tile[j] = [
            col as f32 / across as f32,
            row as f32 / down as f32,
            1.0 / across as f32,
            1.0 / down as f32,
        ];
        let first = &mut u.views[v.light];
        if first[1] == 0 {
            first[0] = j as i32;
        }
        first[1] += 1;
        let tile = vk::Rect2D {
            offset: vk::Offset2D {
                x: (col * res) as i32,
                y: (row * res) as i32,
            },
            extent: vk::Extent2D {
                width: res,
                height: res,
            },
        };
        out.push((tile, v.view_proj));
    }
    Some(ShadowFrame {
        uniforms: u,
        views: out,
    })
}
