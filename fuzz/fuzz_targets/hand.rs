//! URDF text + description TOML -> `Hand`: the input is the URDF, a NUL
//! byte, then the description.
#![no_main]

mod common;

use libfuzzer_sys::fuzz_target;
use prefgrasp::kinematics::Hand;

fuzz_target!(|data: &[u8]| {
    let Some(nul) = data.iter().position(|&b| b == 0) else {
        return;
    };
    let (Some(urdf), Some(toml)) = (common::text(&data[..nul]), common::text(&data[nul + 1..]))
    else {
        return;
    };
    if let Ok(hand) = Hand::from_strs(urdf, toml) {
        common::use_hand(&hand);
    }
});
