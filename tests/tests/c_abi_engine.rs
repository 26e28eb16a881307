//! The C ABI on an engine's Vulkan device (the test plays the engine, with
//! the validation layer on): a context made from the engine's handles, a
//! pyramid recorded into the engine's image on its command buffer and read
//! back, bad input, morphing through the C ABI, and the engine's device and
//! instance still its own after matmip lets go.

use std::ffi::{c_void, CStr};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

use ash::vk;
use ash::vk::Handle;
use matmip::capi::*;

static MESSAGES: Mutex<Vec<String>> = Mutex::new(Vec::new());

unsafe extern "system" fn on_message(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    _: *mut c_void,
) -> vk::Bool32 {
    if severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
            | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
    ) {
        // SAFETY: the layer passes valid callback data.
        let text = unsafe { CStr::from_ptr((*data).p_message) }
            .to_string_lossy()
            .into_owned();
        MESSAGES.lock().unwrap().push(text);
    }
    vk::FALSE
}

struct Engine {
    entry: ash::Entry,
    instance: ash::Instance,
    messenger: (ash::ext::debug_utils::Instance, vk::DebugUtilsMessengerEXT),
    physical: vk::PhysicalDevice,
    device: ash::Device,
    family: u32,
}

impl Engine {
    fn new() -> Engine {
        // SAFETY: plain instance and device creation with valid create infos.
        unsafe {
            let entry = ash::Entry::load().expect("Vulkan loader");
            let app = vk::ApplicationInfo::default().api_version(vk::API_VERSION_1_2);
            let layers = [c"VK_LAYER_KHRONOS_validation".as_ptr()];
            let extensions = [ash::ext::debug_utils::NAME.as_ptr()];
            let instance = entry
                .create_instance(
                    &vk::InstanceCreateInfo::default()
                        .application_info(&app)
                        .enabled_layer_names(&layers)
                        .enabled_extension_names(&extensions),
                    None,
                )
                .expect("instance with the validation layer");
            let loader = ash::ext::debug_utils::Instance::new(&entry, &instance);
            let info = vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::ERROR,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION,
                )
                .pfn_user_callback(Some(on_message));
            let messenger = loader
                .create_debug_utils_messenger(&info, None)
                .expect("messenger");
            let physical = instance.enumerate_physical_devices().expect("devices")[0];
            let family = instance
                .get_physical_device_queue_family_properties(physical)
                .iter()
                .position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE))
                .expect("a compute queue") as u32;
            let priorities = [1.0];
            let queues = [vk::DeviceQueueCreateInfo::default()
                .queue_family_index(family)
                .queue_priorities(&priorities)];
            let device = instance
                .create_device(
                    physical,
                    &vk::DeviceCreateInfo::default().queue_create_infos(&queues),
                    None,
                )
                .expect("device");
            Engine {
                entry,
                instance,
                messenger: (loader, messenger),
                physical,
                device,
                family,
            }
        }
    }

    fn description(&self) -> MatmipVulkanDevice {
        MatmipVulkanDevice {
            get_instance_proc_addr: self.entry.static_fn().get_instance_proc_addr as *const c_void,
            instance: self.instance.handle().as_raw() as *mut c_void,
            physical_device: self.physical.as_raw() as *mut c_void,
            device: self.device.handle().as_raw() as *mut c_void,
            queue_family: self.family,
            queue_index: 0,
            storage_buffer_16bit: 0,
            shader_float16: 0,
        }
    }

    fn memory_type(&self, bits: u32, flags: vk::MemoryPropertyFlags) -> u32 {
        // SAFETY: a physical device of this instance.
        let props = unsafe {
            self.instance
                .get_physical_device_memory_properties(self.physical)
        };
        (0..props.memory_type_count)
            .find(|&i| {
                bits & (1 << i) != 0
                    && props.memory_types[i as usize]
                        .property_flags
                        .contains(flags)
            })
            .expect("memory type")
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        // SAFETY: the engine destroys what it created, after matmip let go.
        unsafe {
            self.device.destroy_device(None);
            self.messenger
                .0
                .destroy_debug_utils_messenger(self.messenger.1, None);
            self.instance.destroy_instance(None);
        }
    }
}

fn ok(status: MatmipStatus) {
    // SAFETY: the last error is a valid C string.
    let message = unsafe { CStr::from_ptr(matmip_last_error_message()) }
        .to_string_lossy()
        .into_owned();
    assert_eq!(status, MatmipStatus::Success, "{message}");
}

fn sample() -> std::ffi::CString {
    std::ffi::CString::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../examples/data/bricks"
    ))
    .unwrap()
}

#[test]
fn levels_recorded_into_the_engines_image_read_back_as_matmip_reads_them() {
    let engine = Engine::new();
    let mut ctx = null_mut();
    // SAFETY: live engine handles; valid out pointers throughout.
    unsafe {
        ok(matmip_context_create_from_vulkan(
            &engine.description(),
            &mut ctx,
        ));
        let mut material = null_mut();
        ok(matmip_material_load_folder(
            sample().as_ptr(),
            &mut material,
        ));
        let mut pyramid = null_mut();
        ok(matmip_pyramid_generate(
            ctx,
            material,
            MatmipFilter::Box as u32,
            MatmipBrdf::Ggx as u32,
            null(),
            None,
            null_mut(),
            &mut pyramid,
        ));
        let mut levels = 0;
        ok(matmip_pyramid_level_count(pyramid, &mut levels));
        let mut format = 0;
        ok(matmip_map_vk_format(
            MatmipMap::BaseColor as u32,
            &mut format,
        ));
        assert_eq!(format, vk::Format::R8G8B8A8_SRGB.as_raw() as u32);

        let d = &engine.device;
        let image_info = vk::ImageCreateInfo::default()
            .image_type(vk::ImageType::TYPE_2D)
            .format(vk::Format::R8G8B8A8_SRGB)
            .extent(vk::Extent3D {
                width: 384,
                height: 256,
                depth: 1,
            })
            .mip_levels(levels)
            .array_layers(1)
            .samples(vk::SampleCountFlags::TYPE_1)
            .usage(vk::ImageUsageFlags::TRANSFER_DST | vk::ImageUsageFlags::TRANSFER_SRC);
        let image = d.create_image(&image_info, None).unwrap();
        let req = d.get_image_memory_requirements(image);
        let image_memory = d
            .allocate_memory(
                &vk::MemoryAllocateInfo::default()
                    .allocation_size(req.size)
                    .memory_type_index(
                        engine.memory_type(
                            req.memory_type_bits,
                            vk::MemoryPropertyFlags::DEVICE_LOCAL,
                        ),
                    ),
                None,
            )
            .unwrap();
        d.bind_image_memory(image, image_memory, 0).unwrap();
        let (level, w, h) = (3u32, 48u32, 32u32);
        let readback = d
            .create_buffer(
                &vk::BufferCreateInfo::default()
                    .size((w * h * 4) as u64)
                    .usage(vk::BufferUsageFlags::TRANSFER_DST),
                None,
            )
            .unwrap();
        let req = d.get_buffer_memory_requirements(readback);
        let host = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let readback_memory = d
            .allocate_memory(
                &vk::MemoryAllocateInfo::default()
                    .allocation_size(req.size)
                    .memory_type_index(engine.memory_type(req.memory_type_bits, host)),
                None,
            )
            .unwrap();
        d.bind_buffer_memory(readback, readback_memory, 0).unwrap();
        let pool = d
            .create_command_pool(
                &vk::CommandPoolCreateInfo::default().queue_family_index(engine.family),
                None,
            )
            .unwrap();
        let cmd = d
            .allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(pool)
                    .command_buffer_count(1),
            )
            .unwrap()[0];
        d.begin_command_buffer(cmd, &vk::CommandBufferBeginInfo::default())
            .unwrap();
        let all = vk::ImageSubresourceRange::default()
            .aspect_mask(vk::ImageAspectFlags::COLOR)
            .level_count(levels)
            .layer_count(1);
        let to_dst = vk::ImageMemoryBarrier::default()
            .old_layout(vk::ImageLayout::UNDEFINED)
            .new_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .dst_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .image(image)
            .subresource_range(all);
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TOP_OF_PIPE,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[to_dst],
        );
        let mut upload = null_mut();
        let cmd_ptr = cmd.as_raw() as *mut c_void;
        ok(matmip_pyramid_record_image(
            ctx,
            pyramid,
            MatmipMap::BaseColor as u32,
            0,
            levels,
            format,
            cmd_ptr,
            image.as_raw(),
            &mut upload,
        ));
        let to_src = vk::ImageMemoryBarrier::default()
            .old_layout(vk::ImageLayout::TRANSFER_DST_OPTIMAL)
            .new_layout(vk::ImageLayout::TRANSFER_SRC_OPTIMAL)
            .src_access_mask(vk::AccessFlags::TRANSFER_WRITE)
            .dst_access_mask(vk::AccessFlags::TRANSFER_READ)
            .image(image)
            .subresource_range(all);
        d.cmd_pipeline_barrier(
            cmd,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::TRANSFER,
            vk::DependencyFlags::empty(),
            &[],
            &[],
            &[to_src],
        );
        let region = vk::BufferImageCopy::default()
            .image_subresource(
                vk::ImageSubresourceLayers::default()
                    .aspect_mask(vk::ImageAspectFlags::COLOR)
                    .mip_level(level)
                    .layer_count(1),
            )
            .image_extent(vk::Extent3D {
                width: w,
                height: h,
                depth: 1,
            });
        d.cmd_copy_image_to_buffer(
            cmd,
            image,
            vk::ImageLayout::TRANSFER_SRC_OPTIMAL,
            readback,
            &[region],
        );
        d.end_command_buffer(cmd).unwrap();
        let queue = d.get_device_queue(engine.family, 0);
        d.queue_submit(
            queue,
            &[vk::SubmitInfo::default().command_buffers(&[cmd])],
            vk::Fence::null(),
        )
        .unwrap();
        d.queue_wait_idle(queue).unwrap();
        ok(matmip_image_upload_destroy(upload));

        let ptr = d
            .map_memory(
                readback_memory,
                0,
                vk::WHOLE_SIZE,
                vk::MemoryMapFlags::empty(),
            )
            .unwrap() as *const u8;
        let from_image = std::slice::from_raw_parts(ptr, (w * h * 4) as usize).to_vec();
        d.unmap_memory(readback_memory);
        let mut expected = vec![0u8; (w * h * 4) as usize];
        ok(matmip_pyramid_read(
            pyramid,
            level,
            MatmipMap::BaseColor as u32,
            MatmipPixelFormat::Rgba8Unorm as u32,
            expected.as_mut_ptr().cast(),
            (w * 4) as usize,
            expected.len(),
        ));
        assert_eq!(from_image, expected, "level {level} in the engine's image");

        // Bad input: wrong format, levels out of range, null command buffer.
        let mut bad = null_mut();
        assert_eq!(
            matmip_pyramid_record_image(
                ctx,
                pyramid,
                MatmipMap::Normal as u32,
                0,
                1,
                format,
                cmd_ptr,
                image.as_raw(),
                &mut bad
            ),
            MatmipStatus::InvalidArgument
        );
        assert!(CStr::from_ptr(matmip_last_error_message())
            .to_string_lossy()
            .contains("VK_FORMAT_R16G16B16A16_SFLOAT"));
        assert_eq!(
            matmip_pyramid_record_image(
                ctx,
                pyramid,
                MatmipMap::BaseColor as u32,
                5,
                levels,
                format,
                cmd_ptr,
                image.as_raw(),
                &mut bad
            ),
            MatmipStatus::InvalidArgument
        );
        assert_eq!(
            matmip_pyramid_record_image(
                ctx,
                pyramid,
                MatmipMap::BaseColor as u32,
                0,
                1,
                format,
                null_mut(),
                image.as_raw(),
                &mut bad
            ),
            MatmipStatus::NullPointer
        );

        ok(matmip_pyramid_destroy(pyramid));
        ok(matmip_material_destroy(material));
        ok(matmip_context_destroy(ctx));
        // The engine's device is still its own: it can still work and be destroyed by it.
        d.device_wait_idle().unwrap();
        d.destroy_command_pool(pool, None);
        d.destroy_buffer(readback, None);
        d.free_memory(readback_memory, None);
        d.destroy_image(image, None);
        d.free_memory(image_memory, None);
    }
    drop(engine);
    let messages = MESSAGES.lock().unwrap();
    assert!(
        messages.is_empty(),
        "validation reported:\n{}",
        messages.join("\n")
    );
}

#[test]
fn an_engine_device_without_what_matmip_needs_is_refused() {
    let engine = Engine::new();
    let mut ctx = null_mut();
    let no_such_family = MatmipVulkanDevice {
        queue_family: 99,
        ..engine.description()
    };
    // SAFETY: live handles except the queue family, which is the point.
    unsafe {
        assert_eq!(
            matmip_context_create_from_vulkan(&no_such_family, &mut ctx),
            MatmipStatus::NoDevice
        );
        assert!(CStr::from_ptr(matmip_last_error_message())
            .to_string_lossy()
            .contains("not a compute queue"));
        assert_eq!(
            matmip_context_create_from_vulkan(null(), &mut ctx),
            MatmipStatus::NullPointer
        );
        let no_device = MatmipVulkanDevice {
            device: null_mut(),
            ..engine.description()
        };
        assert_eq!(
            matmip_context_create_from_vulkan(&no_device, &mut ctx),
            MatmipStatus::NullPointer
        );
    }
}

#[test]
fn morphing_through_the_c_abi() {
    let mut ctx = null_mut();
    let options = MatmipContextOptions {
        validation: 1,
        device: null(),
        backend: 1,
    };
    // SAFETY: valid pointers throughout.
    unsafe {
        ok(matmip_context_create(&options, &mut ctx));
        let mut a = null_mut();
        ok(matmip_material_load_folder(sample().as_ptr(), &mut a));
        let mut grid = null_mut();
        ok(matmip_warp_grid_compute(
            a,
            a,
            MatmipChannel::Height as u32 | MatmipChannel::Color as u32,
            33,
            &mut grid,
        ));
        let mut morphed = null_mut();
        ok(matmip_morph(ctx, a, a, grid, 0.5, &mut morphed));
        let (mut w, mut h) = (0, 0);
        ok(matmip_material_size(morphed, &mut w, &mut h));
        assert_eq!((w, h), (384, 256));
        let mut pixels = vec![0u8; (w * h * 3) as usize];
        ok(matmip_material_read(
            morphed,
            MatmipMap::BaseColor as u32,
            MatmipPixelFormat::Rgb8Unorm as u32,
            pixels.as_mut_ptr().cast(),
            (w * 3) as usize,
            pixels.len(),
        ));
        assert!(pixels.iter().any(|&p| p > 0));
        assert_eq!(
            matmip_morph(ctx, a, a, grid, 1.5, &mut morphed),
            MatmipStatus::InvalidArgument,
            "alpha outside [0, 1]"
        );
        assert_eq!(
            matmip_warp_grid_compute(a, a, 1 << 9, 33, &mut grid),
            MatmipStatus::InvalidArgument,
            "unknown channel bit"
        );
        let path = std::env::temp_dir().join(format!("matmip-capi-{}.grid", std::process::id()));
        let c_path = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
        ok(matmip_warp_grid_save(grid, c_path.as_ptr()));
        let mut loaded = null_mut();
        ok(matmip_warp_grid_load(c_path.as_ptr(), &mut loaded));
        std::fs::write(&path, b"5\n0 0\n").unwrap();
        assert_eq!(
            matmip_warp_grid_load(c_path.as_ptr(), &mut grid),
            MatmipStatus::InvalidData,
            "corrupt grid file"
        );
        let _ = std::fs::remove_file(&path);
        for g in [grid, loaded] {
            ok(matmip_warp_grid_destroy(g));
        }
        assert_eq!(
            matmip_warp_grid_destroy(loaded),
            MatmipStatus::InvalidHandle,
            "destroyed twice"
        );
        ok(matmip_material_destroy(morphed));
        ok(matmip_material_destroy(a));
        ok(matmip_context_destroy(ctx));
    }
}
