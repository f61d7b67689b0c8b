//! The source tree's shape, as ARCHITECTURE.md states it: no source file
//! over 900 lines, and no two sibling modules of a crate that import each
//! other (a module may use its parent's items; siblings depend one way).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn rust_files(dir: &Path, found: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            rust_files(&path, found);
        } else if path.extension().is_some_and(|ext| ext == "rs") {
            found.push(path);
        }
    }
}

/// Every crate's and test folder's `.rs` files, `fuzz` and `target` aside.
fn sources() -> Vec<PathBuf> {
    let mut found = Vec::new();
    for top in ["crates", "tests"] {
        rust_files(&repo().join(top), &mut found);
    }
    found.retain(|path| !path.components().any(|c| c.as_os_str() == "fuzz" || c.as_os_str() == "target"));
    found
}

#[test]
fn no_source_file_is_over_900_lines() {
    let long: Vec<String> = sources()
        .into_iter()
        .filter_map(|path| {
            let lines = std::fs::read_to_string(&path).unwrap().lines().count();
            (lines > 900).then(|| format!("{} ({lines} lines)", path.strip_prefix(repo()).unwrap().display()))
        })
        .collect();
    assert!(long.is_empty(), "split by concern: {long:?}");
}

/// The module path of a source file under its crate's `src`: `a/b.rs` and
/// `a/b/mod.rs` are `[a, b]`; `lib.rs` and `main.rs` the root.
fn module_of(src: &Path, path: &Path) -> Vec<String> {
    let mut parts: Vec<String> =
        path.strip_prefix(src).unwrap().with_extension("").iter().map(|p| p.to_string_lossy().into_owned()).collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib" | "main")) {
        parts.pop();
    }
    parts
}

/// The modules that a file's non-test code names: `crate::a::b…`,
/// `crate::{a, b}`, `super::x…`, and `use x::…` of a child it declares;
/// each resolved to the deepest module that has a file.
fn named_modules(module: &[String], text: &str, files: &BTreeSet<Vec<String>>) -> BTreeSet<Vec<String>> {
    let code = text.split("#[cfg(test)]").next().unwrap_or(text);
    let resolve = |path: Vec<String>| -> Option<Vec<String>> {
        (0..=path.len()).rev().map(|n| path[..n].to_vec()).find(|prefix| files.contains(prefix))
    };
    let segments = |rest: &str| -> Vec<String> {
        rest.split("::")
            .map(|s| {
                s.trim()
                    .chars()
                    .take_while(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || *c == '_')
                    .collect::<String>()
            })
            .take_while(|s| !s.is_empty())
            .collect()
    };
    let mut named = BTreeSet::new();
    for (word, base) in [("crate::", Vec::new()), ("super::", module[..module.len().saturating_sub(1)].to_vec())] {
        for (at, _) in code.match_indices(word) {
            let before = code[..at].chars().last();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                continue;
            }
            let rest = &code[at + word.len()..];
            let groups: Vec<&str> = if let Some(inner) = rest.strip_prefix('{') {
                inner.split('}').next().unwrap_or("").split(',').collect()
            } else {
                vec![rest]
            };
            for group in groups {
                let mut path = base.clone();
                path.extend(segments(group));
                named.extend(resolve(path));
            }
        }
    }
    for line in code.lines() {
        let line = line.trim_start().trim_start_matches("pub ").trim_start_matches("pub(crate) ");
        if let Some(rest) = line.strip_prefix("use ") {
            let mut child = module.to_vec();
            child.extend(segments(rest).into_iter().take(1));
            if files.contains(&child) {
                named.insert(child);
            }
        }
    }
    named.remove(module);
    named
}

#[test]
fn no_two_sibling_modules_import_each_other() {
    let mut circles = Vec::new();
    for krate in std::fs::read_dir(repo().join("crates")).unwrap().flatten() {
        let src = krate.path().join("src");
        if !src.is_dir() {
            continue;
        }
        let mut paths = Vec::new();
        rust_files(&src, &mut paths);
        let modules: BTreeMap<Vec<String>, PathBuf> = paths.iter().map(|p| (module_of(&src, p), p.clone())).collect();
        let files: BTreeSet<Vec<String>> = modules.keys().cloned().collect();
        let named: BTreeMap<&Vec<String>, BTreeSet<Vec<String>>> = modules
            .iter()
            .map(|(module, path)| (module, named_modules(module, &std::fs::read_to_string(path).unwrap(), &files)))
            .collect();
        for (a, a_names) in &named {
            for (b, b_names) in &named {
                let family = a.as_slice().starts_with(b.as_slice()) || b.as_slice().starts_with(a.as_slice());
                if a < b && !family && a_names.contains(*b) && b_names.contains(*a) {
                    circles.push(format!(
                        "{}: {} <-> {}",
                        krate.file_name().to_string_lossy(),
                        a.join("::"),
                        b.join("::")
                    ));
                }
            }
        }
    }
    assert!(circles.is_empty(), "siblings that import each other: {circles:?}");
}
