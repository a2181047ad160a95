//! The layout rule of issue 29: inside every crate of the workspace, no two
//! modules import each other (a parent and its own child modules aside).
//! A module `a` imports `b` when its code (comments and its test module
//! left out) names `crate::b` (or `super::b` from a top-level module).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Module path (`a::b`) to its code without comments and tests.
fn modules(src: &Path) -> BTreeMap<String, String> {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut out = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(src).expect("under src").with_extension("");
        let name = rel
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join("::");
        if name == "lib" || name == "main" {
            continue;
        }
        let name = name.strip_suffix("::mod").unwrap_or(&name).to_owned();
        let text = std::fs::read_to_string(&f).expect("readable");
        let text = match text.find("#[cfg(test)]\nmod tests") {
            Some(i) => &text[..i],
            None => &text[..],
        };
        let code: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        out.insert(name, code);
    }
    out
}

/// Whether `code` names `prefix` + `module` as a whole path segment.
fn names(code: &str, prefix: &str, module: &str) -> bool {
    let needle = format!("{prefix}{module}");
    code.match_indices(&needle).any(|(i, _)| {
        let before_ok = i == 0
            || !code[..i]
                .chars()
                .next_back()
                .is_some_and(|c| c.is_alphanumeric() || c == '_');
        let after = code[i + needle.len()..].chars().next();
        before_ok && !after.is_some_and(|c| c.is_alphanumeric() || c == '_')
    })
}

fn imports(mods: &BTreeMap<String, String>, a: &str, b: &str) -> bool {
    let related = a.starts_with(&format!("{b}::")) || b.starts_with(&format!("{a}::"));
    if a == b || related {
        return false;
    }
    let code = &mods[a];
    names(code, "crate::", b) || (!a.contains("::") && names(code, "super::", b))
}

#[test]
fn no_two_modules_import_each_other() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut crates = vec![root.to_path_buf()];
    let mut members: Vec<PathBuf> = std::fs::read_dir(root.join("crates"))
        .expect("crates/")
        .flatten()
        .map(|e| e.path())
        .collect();
    members.sort();
    crates.extend(members);
    let mut cycles = Vec::new();
    let mut checked = 0;
    for c in &crates {
        let mods = modules(&c.join("src"));
        let names: Vec<&String> = mods.keys().collect();
        checked += names.len();
        for (i, a) in names.iter().enumerate() {
            for b in &names[i + 1..] {
                if imports(&mods, a, b) && imports(&mods, b, a) {
                    cycles.push(format!("{}: {a} <-> {b}", c.display()));
                }
            }
        }
    }
    assert!(checked > 50, "only {checked} modules found");
    assert!(
        cycles.is_empty(),
        "modules importing each other:\n{}",
        cycles.join("\n")
    );
}

/// The rule's own check: a pair that does import each other is caught.
#[test]
fn a_mutual_import_is_caught() {
    let mut mods = BTreeMap::new();
    mods.insert("a".to_owned(), "use crate::b::X;".to_owned());
    mods.insert("b".to_owned(), "fn f() { crate::a::g() }".to_owned());
    mods.insert("bb".to_owned(), "use crate::a;".to_owned());
    assert!(imports(&mods, "a", "b") && imports(&mods, "b", "a"));
    // `crate::bb` is not `crate::b`, and a parent and its child are related
    mods.insert("a::c".to_owned(), "use crate::a::X;".to_owned());
    assert!(!imports(&mods, "bb", "b"));
    assert!(!imports(&mods, "a::c", "a"));
}
