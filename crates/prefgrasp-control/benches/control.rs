//! Benches of the assistance strategies (filled in by issue 4).

fn main() {}
