//! The command-line start the examples share (`#[path = "common/args.rs"]
//! mod args;`): the arguments after the program name one at a time, a
//! flag's value and a whole number with the messages the examples print,
//! and the exit with status 2 on a bad command line.

// Each example uses the part it needs.
#![allow(dead_code)]

use std::str::FromStr;

/// The arguments after the program name, with the usage text that ends
/// every message about them.
pub struct CommandLine {
    args: std::iter::Skip<std::env::Args>,
    usage: &'static str,
}

impl CommandLine {
    /// The process's arguments after the program name.
    pub fn new(usage: &'static str) -> Self {
        Self {
            args: std::env::args().skip(1),
            usage,
        }
    }

    /// The next argument (a flag, or a value nobody asked for).
    pub fn next_flag(&mut self) -> Option<String> {
        self.args.next()
    }

    /// The value after the flag `name`: `"{name} needs a value"` and the
    /// usage when none is left.
    pub fn value(&mut self, name: &str) -> Result<String, String> {
        let usage = self.usage;
        self.args
            .next()
            .ok_or_else(|| format!("{name} needs a value\n{usage}"))
    }

    /// The value after the flag `name` as a whole number (or any `T`):
    /// "{name}: `{v}` is not a whole number" and the usage when it is not
    /// one.
    pub fn whole<T: FromStr>(&mut self, name: &str) -> Result<T, String> {
        let v = self.value(name)?;
        v.parse()
            .map_err(|_| format!("{name}: `{v}` is not a whole number\n{}", self.usage))
    }

    /// The value after the flag `name` as a finite positive number:
    /// "{name}: `{v}` is not a positive number" and the usage when it is
    /// not one.
    pub fn positive(&mut self, name: &str) -> Result<f64, String> {
        let v = self.value(name)?;
        v.parse()
            .ok()
            .filter(|x: &f64| x.is_finite() && *x > 0.0)
            .ok_or_else(|| format!("{name}: `{v}` is not a positive number\n{}", self.usage))
    }

    /// The message about an argument no example takes: "unknown
    /// {kind} `{other}`" and the usage.
    pub fn unknown(&self, kind: &str, other: &str) -> String {
        format!("unknown {kind} `{other}`\n{}", self.usage)
    }

    /// The usage text.
    pub fn usage(&self) -> &'static str {
        self.usage
    }
}

/// The parsed arguments, or their error printed and the process ended
/// with status 2 (a bad command line).
pub fn or_exit<T>(parsed: Result<T, String>) -> T {
    match parsed {
        Ok(a) => a,
        Err(msg) => {
            eprintln!("{msg}");
            std::process::exit(2);
        }
    }
}
