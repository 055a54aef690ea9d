//! Text-shaped inputs holding several parts: NUL-separated, so that real files seed the
//! corpus unchanged (the first part) and the fuzzer's mutations stay readable.

/// The parts of `data` between NUL bytes (at least one, possibly empty).
pub fn nul_separated(data: &[u8]) -> impl Iterator<Item = &[u8]> {
    data.split(|&b| b == 0)
}

/// The first NUL-separated part and everything after that NUL (empty without one).
pub fn first_and_rest(data: &[u8]) -> (&[u8], &[u8]) {
    match data.iter().position(|&b| b == 0) {
        Some(at) => (&data[..at], &data[at + 1..]),
        None => (data, &[]),
    }
}
