//! `matmip info`: the device, its driver, limits and the features matmip uses.

use clap::Args;
use matmip::{BackendKind, Context, ContextOptions, Result};

#[derive(Args)]
pub struct InfoArgs {
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &InfoArgs) -> Result<()> {
    let ctx = Context::new(&ContextOptions::default())?;
    let chosen = ctx.device_info();
    let devices = ctx.list_devices()?;
    let kernels: Vec<&str> = matmip::kernels().iter().map(|k| k.name).collect();
    let auto = BackendKind::auto_on(chosen);
    if args.json {
        let json = serde_json::json!({ "device": chosen, "devices": devices, "validation": ctx.validation_enabled(), "kernels": kernels, "auto_backend": auto.name() });
        println!(
            "{}",
            serde_json::to_string_pretty(&json).unwrap_or_default()
        );
        return Ok(());
    }
    let d = chosen;
    let mib = |b: u64| format!("{} MiB", b >> 20);
    println!("device        {} ({}, index {})", d.name, d.kind, d.index);
    println!("driver        {} {}", d.driver_name, d.driver_info);
    println!("Vulkan        {}", d.api_version);
    println!(
        "ids           vendor 0x{:04x}, device 0x{:04x}",
        d.vendor_id, d.device_id
    );
    println!("limits        maxStorageBufferRange {}, maxMemoryAllocationSize {}, minStorageBufferOffsetAlignment {}", mib(d.max_storage_buffer_range), mib(d.max_memory_allocation_size), d.min_storage_buffer_offset_alignment);
    println!("              workgroup invocations {}, workgroup count {:?}, shared memory {} KiB, push constants {} B", d.max_compute_workgroup_invocations, d.max_compute_workgroup_count, d.max_compute_shared_memory_size >> 10, d.max_push_constants_size);
    println!(
        "features      subgroup size {}, shaderFloat16 {}, storageBuffer16BitAccess {}",
        d.subgroup_size, d.shader_float16, d.storage_buffer_16bit
    );
    let ts = if d.timestamps {
        format!("yes ({} ns per tick)", d.timestamp_period_ns)
    } else {
        "no".into()
    };
    println!("timestamps    {ts}");
    println!(
        "validation    {}",
        if ctx.validation_enabled() {
            "on"
        } else {
            "off (MATMIP_VALIDATION=1 turns it on)"
        }
    );
    println!("kernels       {}", kernels.join(", "));
    println!(
        "backend auto  {}",
        match auto {
            BackendKind::Cpu =>
                "the CPU backend (this device is a CPU; --backend vulkan runs on it)",
            _ => "Vulkan on this device",
        }
    );
    println!("all devices   (MATMIP_DEVICE=<index|name> picks one)");
    for dev in &devices {
        let usable = dev
            .unusable_reason()
            .map_or("usable".to_string(), |why| format!("unusable: {why}"));
        println!(
            "  {}: {} ({}, Vulkan {}) {usable}",
            dev.index, dev.name, dev.kind, dev.api_version
        );
    }
    Ok(())
}
