//! `include/nemo.h` is what cbindgen makes of `src/lib.rs`: this fails when the committed
//! header is stale. `NEMO_BLESS=1 cargo test -p nemo-capi --test header` rewrites it.

use std::path::Path;

#[test]
fn the_committed_header_is_cbindgens_output() {
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let config = cbindgen::Config::from_file(crate_dir.join("cbindgen.toml")).unwrap_or_else(|e| panic!("{e}"));
    let bindings = cbindgen::Builder::new()
        .with_crate(crate_dir)
        .with_config(config)
        .generate()
        .unwrap_or_else(|e| panic!("cbindgen: {e}"));
    let mut generated = Vec::new();
    bindings.write(&mut generated);
    let generated = String::from_utf8(generated).unwrap_or_else(|e| panic!("{e}"));
    let path = crate_dir.join("include/nemo.h");
    if std::env::var_os("NEMO_BLESS").is_some() {
        std::fs::write(&path, &generated).unwrap_or_else(|e| panic!("{e}"));
        return;
    }
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        committed == generated,
        "{} is stale: NEMO_BLESS=1 cargo test -p nemo-capi --test header rewrites it",
        path.display()
    );
}
