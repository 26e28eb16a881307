//! Level data staged for a caller's VkImage: every level packed in the
//! image's format in one buffer, and the copies that record it into the
//! image on the caller's command buffer.

use ash::vk;

use super::{Buffer, Context};
use crate::error::{Error, Result};

/// Levels staged for `vkCmdCopyBufferToImage`.
pub struct ImageUpload {
    buffer: Buffer,
    regions: Vec<vk::BufferImageCopy>,
}

impl ImageUpload {
    /// Stages `levels` (width, height and texels already in the image's
    /// format, `texel_bytes` each), the first going to mip level `first_level`.
    pub fn new(
        ctx: &Context,
        levels: &[(u32, u32, Vec<u8>)],
        texel_bytes: usize,
        first_level: u32,
    ) -> Result<ImageUpload> {
        let mut bytes = vec![];
        let mut regions = vec![];
        for (k, (w, h, data)) in levels.iter().enumerate() {
            if data.len() != *w as usize * *h as usize * texel_bytes {
                return Err(Error::InvalidArgument(format!(
                    "level {k}: {} bytes for {w}x{h} texels of {texel_bytes} bytes",
                    data.len()
                )));
            }
            // Offsets stay multiples of 16, hence of the texel size and of 4.
            bytes.resize(bytes.len().next_multiple_of(16), 0);
            let layers = vk::ImageSubresourceLayers::default()
                .aspect_mask(vk::ImageAspectFlags::COLOR)
                .mip_level(first_level + k as u32)
                .layer_count(1);
            regions.push(
                vk::BufferImageCopy::default()
                    .buffer_offset(bytes.len() as u64)
                    .image_subresource(layers)
                    .image_extent(vk::Extent3D {
                        width: *w,
                        height: *h,
                        depth: 1,
                    }),
            );
            bytes.extend(data);
        }
        bytes.resize(bytes.len().next_multiple_of(4).max(4), 0);
        let words: Vec<u32> = bytes
            .chunks_exact(4)
            .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        Ok(ImageUpload {
            buffer: Buffer::upload(ctx, "image upload", &words)?,
            regions,
        })
    }

    /// Records the copy of every staged level into `image` on `command_buffer`.
    ///
    /// # Safety
    /// `command_buffer` is recording and belongs to `ctx`'s device, as does
    /// `image`; the image has TRANSFER_DST usage, a color aspect, the
    /// staged format, at least the staged mip levels at the staged sizes, and
    /// is in TRANSFER_DST_OPTIMAL layout when the copy executes. This upload
    /// must live until the command buffer has finished executing.
    pub unsafe fn record(
        &self,
        ctx: &Context,
        command_buffer: vk::CommandBuffer,
        image: vk::Image,
    ) {
        // SAFETY: per the contract.
        unsafe {
            ctx.device.raw.cmd_copy_buffer_to_image(
                command_buffer,
                self.buffer.raw,
                image,
                vk::ImageLayout::TRANSFER_DST_OPTIMAL,
                &self.regions,
            )
        };
    }
}
