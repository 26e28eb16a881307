//! Reflects every compiled kernel with naga and checks it against what the
//! Rust side declares: storage-buffer bindings, push-constant size and
//! workgroup size. Also checks that every `shaders/*.comp` has a declaration.

use naga::{AddressSpace, ShaderStage};

#[test]
fn kernels_match_their_rust_declarations() {
    for spec in matmip::kernels() {
        let bytes: Vec<u8> = spec.spirv.iter().flat_map(|w| w.to_le_bytes()).collect();
        let module = naga::front::spv::parse_u8_slice(&bytes, &Default::default())
            .unwrap_or_else(|e| panic!("{}: {e}", spec.name));
        let mut bindings: Vec<u32> = module
            .global_variables
            .iter()
            .filter(|(_, v)| matches!(v.space, AddressSpace::Storage { .. }))
            .map(|(_, v)| {
                let b = v.binding.as_ref().expect("storage buffers have bindings");
                assert_eq!(b.group, 0, "{}: all buffers in set 0", spec.name);
                b.binding
            })
            .collect();
        bindings.sort();
        assert_eq!(
            bindings,
            (0..spec.storage_buffers).collect::<Vec<_>>(),
            "{}: bindings",
            spec.name
        );
        let push: u32 = module
            .global_variables
            .iter()
            .filter(|(_, v)| v.space == AddressSpace::Immediate)
            .map(|(_, v)| module.types[v.ty].inner.size(module.to_ctx()))
            .sum();
        assert_eq!(
            push, spec.push_constant_bytes,
            "{}: push-constant bytes",
            spec.name
        );
        let entry = module
            .entry_points
            .iter()
            .find(|e| e.stage == ShaderStage::Compute)
            .expect("a compute entry point");
        assert_eq!(entry.name, "main");
        assert_eq!(
            entry.workgroup_size, spec.workgroup,
            "{}: workgroup size",
            spec.name
        );
    }
}

#[test]
fn every_shader_file_is_declared() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .expect("shaders/")
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".comp"))
                .map(String::from)
        })
        .collect();
    files.sort();
    let mut declared: Vec<String> = matmip::kernels()
        .iter()
        .map(|k| k.name.to_string())
        .collect();
    declared.sort();
    assert_eq!(files, declared);
}
