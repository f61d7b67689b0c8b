//! torch-sys links libtorch but sets no rpath: without one, every test and
//! binary fails with "libtorch_cpu.so: cannot open shared object file".
fn main() {
    let lib = std::env::var("DEP_TCH_LIBTORCH_LIB").expect("torch-sys reports where libtorch lives");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
    // For dependents' build scripts: DEP_OCTOPUS_LIBTORCH_LIB.
    println!("cargo:lib={lib}");
}
