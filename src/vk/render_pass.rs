//! The offscreen render pass and its framebuffers.
//!
//! The render pass clears colour and depth, stores colour for readback and leaves it in
//! TRANSFER_SRC_OPTIMAL; its external dependencies order each frame after the previous one's
//! attachment writes and copy, and the copy after this frame's colour writes.

use std::sync::Arc;

use ash::vk;

use super::device::{Device, DEPTH_FORMAT};
use super::handles::{Framebuffer, RenderPass};
use super::memory::Image;
use crate::{Error, Result};

/// Creates the offscreen render pass for a colour format (+ D32 depth) at `samples` per
/// pixel. With one sample, colour and depth are stored and left in TRANSFER_SRC_OPTIMAL for
/// readback. With several, both multisampled attachments are discarded after the pass and the
/// colour is resolved (box filter, averaging the samples) into a third, single-sample
/// attachment that is read back instead. With `host_read` (one sample, a linear host-visible
/// colour image), colour is left in GENERAL and made visible to the host, which reads it in
/// place. `extras` are the colour attachments of fragment outputs 1, 2, … (the output passes;
/// `None` leaves a location unused), after the others: each cleared, and stored (or, with
/// several samples, resolved into a single-sample attachment after it, which is stored) and
/// left in TRANSFER_SRC_OPTIMAL. Vulkan resolves an integer format by taking one sample's
/// value, any other by averaging.
pub fn create_render_pass(
    device: &Arc<Device>,
    color: vk::Format,
    samples: vk::SampleCountFlags,
    host_read: bool,
    extras: &[Option<vk::Format>],
) -> Result<RenderPass> {
    let single = samples == vk::SampleCountFlags::TYPE_1;
    let host_read = host_read && single;
    let attachment = |format, samples, store: bool, final_layout| {
        vk::AttachmentDescription::default()
            .format(format)
            .samples(samples)
            .load_op(vk::AttachmentLoadOp::CLEAR)
            .store_op(if store {
                vk::AttachmentStoreOp::STORE
            } else {
                vk::AttachmentStoreOp::DONT_CARE
            })
            .stencil_load_op(vk::AttachmentLoadOp::DONT_CARE)
            .stencil_store_op(vk::AttachmentStoreOp::DONT_CARE)
            .initial_layout(vk::ImageLayout::UNDEFINED)
            .final_layout(final_layout)
    };
    let readable = vk::ImageLayout::TRANSFER_SRC_OPTIMAL;
    let mut attachments = if single {
        // Depth is stored so a frame can read coverage back (depth > 0 where a surface is).
        vec![
            attachment(
                color,
                samples,
                true,
                if host_read { vk::ImageLayout::GENERAL } else { readable },
            ),
            attachment(DEPTH_FORMAT, samples, true, readable),
        ]
    } else {
        vec![
            attachment(color, samples, false, vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL),
            attachment(
                DEPTH_FORMAT,
                samples,
                false,
                vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
            ),
        ]
    };
    if !single {
        attachments.push(
            attachment(color, vk::SampleCountFlags::TYPE_1, true, readable).load_op(vk::AttachmentLoadOp::DONT_CARE),
        );
    }
    let mut color_ref = vec![vk::AttachmentReference {
        attachment: 0,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let mut resolve_ref = vec![vk::AttachmentReference {
        attachment: 2,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    }];
    let reference = |attachment| vk::AttachmentReference {
        attachment,
        layout: vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
    };
    for extra in extras {
        let Some(format) = *extra else {
            color_ref.push(reference(vk::ATTACHMENT_UNUSED));
            resolve_ref.push(reference(vk::ATTACHMENT_UNUSED));
            continue;
        };
        if single {
            attachments.push(attachment(format, samples, true, readable));
            color_ref.push(reference(attachments.len() as u32 - 1));
        } else {
            attachments.push(attachment(
                format,
                samples,
                false,
                vk::ImageLayout::COLOR_ATTACHMENT_OPTIMAL,
            ));
            color_ref.push(reference(attachments.len() as u32 - 1));
            let resolved = attachment(format, vk::SampleCountFlags::TYPE_1, true, readable);
            attachments.push(resolved.load_op(vk::AttachmentLoadOp::DONT_CARE));
            resolve_ref.push(reference(attachments.len() as u32 - 1));
        }
    }
    let depth_ref = vk::AttachmentReference {
        attachment: 1,
        layout: vk::ImageLayout::DEPTH_STENCIL_ATTACHMENT_OPTIMAL,
    };
    let mut subpass = vk::SubpassDescription::default()
        .pipeline_bind_point(vk::PipelineBindPoint::GRAPHICS)
        .color_attachments(&color_ref)
        .depth_stencil_attachment(&depth_ref);
    if !single {
        subpass = subpass.resolve_attachments(&resolve_ref);
    }
    let subpasses = [subpass];
    let fragment_tests = vk::PipelineStageFlags::EARLY_FRAGMENT_TESTS | vk::PipelineStageFlags::LATE_FRAGMENT_TESTS;
    let dependencies = [
        // The previous frame's attachment writes and colour copy happen before this frame's.
        vk::SubpassDependency::default()
            .src_subpass(vk::SUBPASS_EXTERNAL)
            .dst_subpass(0)
            .src_stage_mask(
                vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests | vk::PipelineStageFlags::TRANSFER,
            )
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .dst_access_mask(
                vk::AccessFlags::COLOR_ATTACHMENT_WRITE
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_READ
                    | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE,
            ),
        // This frame's colour and depth writes happen before the copies to the readback buffers
        // (and, read in place, before the host reads the colour).
        vk::SubpassDependency::default()
            .src_subpass(0)
            .dst_subpass(vk::SUBPASS_EXTERNAL)
            .src_stage_mask(vk::PipelineStageFlags::COLOR_ATTACHMENT_OUTPUT | fragment_tests)
            .src_access_mask(vk::AccessFlags::COLOR_ATTACHMENT_WRITE | vk::AccessFlags::DEPTH_STENCIL_ATTACHMENT_WRITE)
            .dst_stage_mask(if host_read {
                vk::PipelineStageFlags::TRANSFER | vk::PipelineStageFlags::HOST
            } else {
                vk::PipelineStageFlags::TRANSFER
            })
            .dst_access_mask(if host_read {
                vk::AccessFlags::TRANSFER_READ | vk::AccessFlags::HOST_READ
            } else {
                vk::AccessFlags::TRANSFER_READ
            }),
    ];
    let info = vk::RenderPassCreateInfo::default()
        .attachments(&attachments)
        .subpasses(&subpasses)
        .dependencies(&dependencies);
    // SAFETY: `info` borrows locals that outlive the call.
    let raw = unsafe { device.raw.create_render_pass(&info, None) }.map_err(Error::vk("vkCreateRenderPass"))?;
    Ok(RenderPass::from_raw(
        device,
        raw,
        &format!("render pass {color:?} {samples:?}"),
    ))
}

impl Framebuffer {
    /// A framebuffer of `color`, `depth`, for multisampled passes `resolve`, then the
    /// pass's `extras` that are used, in order (each followed by its resolve attachment in a
    /// multisampled pass).
    pub fn new(
        device: &Arc<Device>,
        pass: &RenderPass,
        color: &Image,
        depth: &Image,
        resolve: Option<&Image>,
        extras: &[&Image],
        extent: vk::Extent2D,
    ) -> Result<Framebuffer> {
        let mut views = vec![color.view, depth.view];
        views.extend(resolve.map(|r| r.view));
        views.extend(extras.iter().map(|e| e.view));
        Framebuffer::of_views(device, pass, &views, extent, "framebuffer")
    }

    /// A framebuffer of `views`, in the order of `pass`'s attachments.
    pub(super) fn of_views(
        device: &Arc<Device>,
        pass: &RenderPass,
        views: &[vk::ImageView],
        extent: vk::Extent2D,
        name: &str,
    ) -> Result<Framebuffer> {
        let info = vk::FramebufferCreateInfo::default()
            .render_pass(pass.raw)
            .attachments(views)
            .width(extent.width)
            .height(extent.height)
            .layers(1);
        // SAFETY: the views and pass are live and compatible (same formats and sample count).
        let raw = unsafe { device.raw.create_framebuffer(&info, None) }.map_err(Error::vk("vkCreateFramebuffer"))?;
        Ok(Framebuffer::from_raw(device, raw, name))
    }
}
