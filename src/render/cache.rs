//! The pipeline cache: every long-lived object a pipeline is made of — shader modules, the two
//! descriptor set and pipeline layouts, render passes, pipelines and samplers — created the
//! first time a plan needs it and kept for the renderer's life. Its invariant: an object is
//! created once per key, and none is destroyed while the renderer lives (a pending frame may
//! use any of them; the renderer waits for its frames before dropping the cache).

use std::collections::HashMap;
use std::sync::Arc;

use ash::vk;

use super::program::{spirv, PassKey, PipelineKind};
use crate::vk::{
    self as gpu, DescriptorSetLayout, Device, GraphicsPipelineDesc, Pipeline, PipelineLayout, RenderPass, Sampler,
    SamplerDesc, ShaderModule,
};
use crate::{Error, Result};

/// See the module docs.
pub(super) struct PipelineCache {
    // Field order is drop order: pipelines before the passes, layouts and modules they use.
    pipelines: HashMap<(PipelineKind, PassKey), Pipeline>,
    /// One sampler per kind of texture sampling met so far.
    samplers: HashMap<SamplerDesc, Sampler>,
    passes: HashMap<PassKey, RenderPass>,
    modules: HashMap<&'static str, ShaderModule>,
    /// By [`PipelineKind::layout`]: the uniform block, with the texture (binding 1), the
    /// normal map (binding 2) and the material maps (3 to 5) by bits. A layout per combination
    /// rather than one with unwritten bindings, which crash lavapipe (Mesa 22.3).
    layouts: Vec<(PipelineLayout, DescriptorSetLayout)>,
    /// Pipelines created so far.
    created: usize,
    device: Arc<Device>,
}

impl PipelineCache {
    /// The cache of `device`, with its eight layouts.
    pub(super) fn new(device: &Arc<Device>) -> Result<PipelineCache> {
        let binding = |binding: u32, ty: vk::DescriptorType, stages: vk::ShaderStageFlags| {
            vk::DescriptorSetLayoutBinding::default()
                .binding(binding)
                .descriptor_type(ty)
                .descriptor_count(1)
                .stage_flags(stages)
        };
        let ubo = binding(
            0,
            vk::DescriptorType::UNIFORM_BUFFER_DYNAMIC,
            vk::ShaderStageFlags::VERTEX | vk::ShaderStageFlags::FRAGMENT,
        );
        let sampled = |b: u32| {
            binding(
                b,
                vk::DescriptorType::COMBINED_IMAGE_SAMPLER,
                vk::ShaderStageFlags::FRAGMENT,
            )
        };
        // Layout i binds the base colour texture where bit 0 is set, the normal map where bit
        // 1 is, the material maps where bit 2 is.
        let mut layouts = Vec::with_capacity(8);
        for i in 0..8 {
            let mut bindings = vec![ubo];
            let parts = [(1, &[1][..]), (2, &[2][..]), (4, &[3, 4, 5][..])];
            for (bit, at) in parts {
                if i & bit != 0 {
                    bindings.extend(at.iter().map(|&b| sampled(b)));
                }
            }
            let set = DescriptorSetLayout::new(device, &bindings, &format!("set layout {i}"))?;
            let pipeline = PipelineLayout::new(device, &[&set], &format!("pipeline layout {i}"))?;
            layouts.push((pipeline, set));
        }
        Ok(PipelineCache {
            pipelines: HashMap::new(),
            samplers: HashMap::new(),
            passes: HashMap::new(),
            modules: HashMap::new(),
            layouts,
            created: 0,
            device: device.clone(),
        })
    }

    /// The pipeline `kind` in `pass`'s render pass, if created.
    pub(super) fn pipeline(&self, kind: PipelineKind, pass: PassKey) -> Option<&Pipeline> {
        self.pipelines.get(&(kind, pass))
    }

    /// The render pass `key` describes, if created.
    pub(super) fn pass(&self, key: PassKey) -> Option<&RenderPass> {
        self.passes.get(&key)
    }

    /// Pipeline layout `i` (see [`PipelineKind::layout`]).
    pub(super) fn pipeline_layout(&self, i: usize) -> &PipelineLayout {
        &self.layouts[i].0
    }

    /// The descriptor set layout of pipeline layout `i`.
    pub(super) fn set_layout(&self, i: usize) -> &DescriptorSetLayout {
        &self.layouts[i].1
    }

    /// The sampler `desc` describes, created the first time.
    pub(super) fn sampler(&mut self, desc: &SamplerDesc) -> Result<&Sampler> {
        if !self.samplers.contains_key(desc) {
            let sampler = Sampler::new(&self.device, desc)?;
            self.samplers.insert(*desc, sampler);
        }
        self.samplers
            .get(desc)
            .ok_or(Error::Internal("a sampler just created".into()))
    }

    /// How many pipelines it has created.
    pub(super) fn created(&self) -> usize {
        self.created
    }
}

impl PipelineCache {
    fn module(&mut self, name: &'static str) -> Result<vk::ShaderModule> {
        if let Some(m) = self.modules.get(name) {
            return Ok(m.raw);
        }
        let spv = spirv(name).ok_or(Error::Shader {
            name,
            message: "not embedded".into(),
        })?;
        let m = ShaderModule::new(&self.device, name, spv)?;
        let raw = m.raw;
        self.modules.insert(name, m);
        Ok(raw)
    }

    /// Creates the render pass `pass_key` describes, once per renderer.
    pub(super) fn ensure_pass(&mut self, pass_key: PassKey) -> Result<()> {
        if !self.passes.contains_key(&pass_key) {
            let pass = gpu::create_render_pass(
                &self.device,
                pass_key.format,
                pass_key.samples,
                pass_key.host_read,
                &pass_key.outputs.formats(),
            )?;
            self.passes.insert(pass_key, pass);
        }
        Ok(())
    }

    /// Creates the pipeline `kind` in `pass_key`'s render pass, once per renderer.
    pub(super) fn ensure_pipeline(&mut self, kind: PipelineKind, pass_key: PassKey) -> Result<()> {
        if self.pipelines.contains_key(&(kind, pass_key)) {
            return Ok(());
        }
        self.ensure_pass(pass_key)?;
        if kind == PipelineKind::Edges && pass_key.outputs.any() && !self.device.independent_blend {
            return Err(Error::Unsupported(
                "silhouettes beside the normal or id pass (the device lacks the independentBlend feature)".into(),
            ));
        }
        let (vert, frag, layout, spec, cull) = kind.program(pass_key)?;
        self.module(vert)?;
        self.module(frag)?;
        let (Some(vm), Some(fm), Some(pass)) = (
            self.modules.get(vert),
            self.modules.get(frag),
            self.passes.get(&pass_key),
        ) else {
            return Err(Error::Shader {
                name: "mesh",
                message: "module missing".into(),
            });
        };
        let name = format!("pipeline {kind:?} {pass_key:?}");
        let pipeline = gpu::create_graphics_pipeline(
            &self.device,
            &GraphicsPipelineDesc {
                name: &name,
                vertex: vm,
                fragment: fm,
                spec_constants: &spec,
                layout: &layout,
                pipeline_layout: &self.layouts[kind.layout()].0,
                render_pass: pass,
                lines: kind == PipelineKind::Edges,
                cull: cull.flags(),
                samples: pass_key.samples,
                sample_shading: matches!(kind, PipelineKind::Mesh(m) if m.per_sample),
                extra_attachments: pass_key.outputs.formats().len(),
                writes_extras: kind != PipelineKind::Edges,
            },
        )?;
        self.pipelines.insert((kind, pass_key), pipeline);
        self.created += 1;
        Ok(())
    }
}
