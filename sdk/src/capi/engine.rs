//! Engine integration through the C ABI: a context on the engine's own
//! Vulkan device, and pyramid levels recorded into the engine's VkImages on
//! its command buffer.

use std::ffi::c_void;
use std::sync::Arc;

use ash::vk;
use ash::vk::Handle;

use super::MatmipMap;
use super::{
    guard, handle_of, id, insert, write_out, Failure, MatmipContext, MatmipPyramid, MatmipStatus,
    Object,
};
use crate::gpu::{ExternalDevice, ImageUpload};
use crate::material::ktx2::{level_bytes, Ktx2Format};
use crate::material::{LevelMap, NormalConvention};
use crate::{Backend, Context, ContextOptions};

/// Levels staged for an engine's image: made by matmip_pyramid_record_image, destroyed by
/// matmip_image_upload_destroy after the command buffer has executed.
pub struct MatmipImageUpload {
    _private: [u8; 0],
}

/// The engine's Vulkan objects for `matmip_context_create_from_vulkan`.
/// Dispatchable handles are passed as pointers (VkInstance, VkPhysicalDevice,
/// VkDevice as `void*`), so this header needs no vulkan.h.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct MatmipVulkanDevice {
    /// The loader's `vkGetInstanceProcAddr` (a `PFN_vkGetInstanceProcAddr`).
    pub get_instance_proc_addr: *const c_void,
    pub instance: *mut c_void,
    pub physical_device: *mut c_void,
    pub device: *mut c_void,
    /// A queue family with compute support, and the queue in it matmip submits to.
    pub queue_family: u32,
    pub queue_index: u32,
    /// 1 if the engine enabled storageBuffer16BitAccess on `device` (MIPNet then stores f16).
    pub storage_buffer_16bit: u32,
    /// 1 if the engine enabled shaderFloat16.
    pub shader_float16: u32,
}

/// Creates a context on the engine's Vulkan device. The engine keeps
/// ownership: destroy the context before the device and instance. The
/// device must support Vulkan 1.2 and the queue compute (else
/// MATMIP_STATUS_NO_DEVICE). matmip submits to that queue inside its calls
/// and waits for its own work; the engine must not submit to the same
/// queue from another thread during a matmip call (Vulkan's external
/// synchronisation rule for vkQueueSubmit).
///
/// @param device The engine's objects (not NULL); matmip keeps the handles, not the struct.
/// @param out Receives the new context (not NULL); destroy it with matmip_context_destroy.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER if a pointer is NULL;
///   MATMIP_STATUS_NO_DEVICE if the device lacks Vulkan 1.2 or the queue lacks compute;
///   MATMIP_STATUS_VULKAN if a Vulkan call fails.
///
/// # Safety
/// `device` points to live handles of one instance, `get_instance_proc_addr`
/// is the loader's; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_context_create_from_vulkan(
    device: *const MatmipVulkanDevice,
    out: *mut *mut MatmipContext,
) -> MatmipStatus {
    guard("matmip_context_create_from_vulkan", || {
        if device.is_null() {
            return Err(Failure::new(MatmipStatus::NullPointer, "device is null"));
        }
        // SAFETY: non-null, valid per the contract.
        let d = unsafe { *device };
        if d.get_instance_proc_addr.is_null()
            || d.instance.is_null()
            || d.physical_device.is_null()
            || d.device.is_null()
        {
            return Err(Failure::new(
                MatmipStatus::NullPointer,
                "a handle or get_instance_proc_addr of the Vulkan device is null",
            ));
        }
        // SAFETY: a non-null PFN_vkGetInstanceProcAddr per the contract.
        let get_instance_proc_addr: vk::PFN_vkGetInstanceProcAddr =
            unsafe { std::mem::transmute(d.get_instance_proc_addr) };
        let external = ExternalDevice {
            get_instance_proc_addr,
            instance: vk::Instance::from_raw(d.instance as u64),
            physical_device: vk::PhysicalDevice::from_raw(d.physical_device as u64),
            device: vk::Device::from_raw(d.device as u64),
            queue_family: d.queue_family,
            queue_index: d.queue_index,
            storage_buffer_16bit: d.storage_buffer_16bit != 0,
            shader_float16: d.shader_float16 != 0,
        };
        // SAFETY: live handles per the contract.
        let ctx = unsafe { Context::from_external(&external, &ContextOptions::default()) }?;
        write_out(
            out,
            handle_of(insert(Object::Context(Arc::new(Backend::Vulkan(ctx))))?),
            "out",
        )
    })
}

/// The VkFormat matmip records map `map` (a `MatmipMap`) in:
/// VK_FORMAT_R8G8B8A8_SRGB (43) for base color, R16G16B16A16_SFLOAT (97) for
/// normal (unit vector, GL convention) and tensor (a, b, c), R8G8B8A8_UNORM
/// (37) for anisotropy, R16_UNORM (70) for roughness, height and anisotropy
/// roughness, R8_UNORM (9) for metallic (the KTX2 formats of `matmip mips`).
///
/// @param map A MatmipMap value.
/// @param vk_format Receives the VkFormat (not NULL).
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_ARGUMENT for an unknown map.
///
/// # Safety
/// `vk_format` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_map_vk_format(map: u32, vk_format: *mut u32) -> MatmipStatus {
    guard("matmip_map_vk_format", || {
        write_out(
            vk_format,
            Ktx2Format::of_map(MatmipMap::from_u32(map)?.into()).vk_format(),
            "vk_format",
        )
    })
}

/// Records copies of levels `first_level .. first_level + level_count` of
/// map `map` of `pyramid` into mip levels `first_level ..` of the engine's
/// `image` on its `command_buffer` (a VkCommandBuffer in the recording
/// state, from the context's device). The data is staged now, in a buffer
/// that `*out` owns: destroy it only after the command buffer has finished
/// executing.
///
/// Requirements: the context was made by `matmip_context_create_from_vulkan`
/// on the image's device (a context of `matmip_context_create` gives
/// MATMIP_STATUS_INVALID_ARGUMENT); `image` (a VkImage handle as uint64_t) is 2D, has
/// TRANSFER_DST usage, format `vk_format` equal to `matmip_map_vk_format(map)`
/// (else MATMIP_STATUS_INVALID_ARGUMENT), the pyramid's level sizes at those
/// mip levels, and is in VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL when the
/// copies execute. Synchronisation is the engine's: transition the image to
/// TRANSFER_DST_OPTIMAL before, and put a barrier from
/// VK_PIPELINE_STAGE_TRANSFER / VK_ACCESS_TRANSFER_WRITE to its readers after.
///
/// @param context A context from matmip_context_create_from_vulkan.
/// @param pyramid The chain whose levels are copied.
/// @param map A MatmipMap value.
/// @param first_level, level_count The levels copied (level_count >= 1, within the chain).
/// @param vk_format The image's VkFormat; must equal matmip_map_vk_format(map).
/// @param command_buffer A VkCommandBuffer of the context's device in the recording state (not NULL).
/// @param image The VkImage, as a 64-bit handle.
/// @param out Receives the staging upload (not NULL); destroy it with matmip_image_upload_destroy once the command buffer has executed.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_NULL_POINTER; MATMIP_STATUS_INVALID_HANDLE;
///   MATMIP_STATUS_INVALID_ARGUMENT (a context of matmip_context_create, an unknown map, a
///   level range outside the chain, a format that is not the map's); MATMIP_STATUS_VULKAN.
///
/// # Safety
/// `command_buffer` and `image` are live objects of the context's device as
/// stated; `out` is writable.
#[no_mangle]
pub unsafe extern "C" fn matmip_pyramid_record_image(
    context: *const MatmipContext,
    pyramid: *const MatmipPyramid,
    map: u32,
    first_level: u32,
    level_count: u32,
    vk_format: u32,
    command_buffer: *mut c_void,
    image: u64,
    out: *mut *mut MatmipImageUpload,
) -> MatmipStatus {
    guard("matmip_pyramid_record_image", || {
        let backend = super::context(id(context))?;
        let Some(ctx) = backend.context().filter(|c| c.is_borrowed()) else {
            return Err(Failure::new(MatmipStatus::InvalidArgument, "the context was made by matmip_context_create; recording into an engine's image needs one from matmip_context_create_from_vulkan"));
        };
        let levels = super::pyramid(id(pyramid))?;
        let name = LevelMap::from(MatmipMap::from_u32(map)?);
        let format = Ktx2Format::of_map(name);
        if vk_format != format.vk_format() {
            return Err(Failure::new(
                MatmipStatus::InvalidArgument,
                format!(
                    "map {name} is recorded as {} ({}), the image's format is {vk_format}",
                    format.name(),
                    format.vk_format()
                ),
            ));
        }
        let end = first_level
            .checked_add(level_count)
            .filter(|&e| level_count > 0 && e as usize <= levels.len());
        let end = end.ok_or_else(|| {
            Failure::new(
                MatmipStatus::InvalidArgument,
                format!(
                    "levels {first_level} + {level_count} outside the pyramid's {}",
                    levels.len()
                ),
            )
        })?;
        if command_buffer.is_null() || image == 0 {
            return Err(Failure::new(
                MatmipStatus::NullPointer,
                "command_buffer or image is null",
            ));
        }
        let staged: Vec<(u32, u32, Vec<u8>)> = levels[first_level as usize..end as usize]
            .iter()
            .map(|l| {
                (
                    l.width,
                    l.height,
                    level_bytes(l, name, NormalConvention::Gl),
                )
            })
            .collect();
        let upload = ImageUpload::new(ctx, &staged, format.texel_bytes(), first_level)?;
        // SAFETY: a recording command buffer and an image of this device, per the contract.
        unsafe {
            upload.record(
                ctx,
                vk::CommandBuffer::from_raw(command_buffer as u64),
                vk::Image::from_raw(image),
            )
        };
        write_out(
            out,
            handle_of(insert(Object::ImageUpload(Arc::new(upload)))?),
            "out",
        )
    })
}

/// Destroys an image upload (null is ignored), after its command buffer finished.
///
/// @param upload An upload, or NULL.
/// @return MATMIP_STATUS_SUCCESS; MATMIP_STATUS_INVALID_HANDLE if it is not an upload.
#[no_mangle]
pub extern "C" fn matmip_image_upload_destroy(upload: *mut MatmipImageUpload) -> MatmipStatus {
    super::destroy(id(upload), "image_upload")
}
