//! This package's binary links libtorch through octopus-bdq; torch-sys sets
//! no rpath, so set one from the folder octopus-bdq reports.
fn main() {
    let lib = std::env::var("DEP_OCTOPUS_LIBTORCH_LIB").expect("octopus-bdq reports where libtorch lives");
    println!("cargo:rustc-link-arg=-Wl,-rpath,{lib}");
}
