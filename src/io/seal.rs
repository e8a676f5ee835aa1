//! The seal: a short text header in the HDF5 user block (the first 512
//! bytes, which the HDF5 library skips) holding the file's length and the
//! CRC-32 of everything after the user block. It is checked before the
//! HDF5 library sees the file, because the library can crash, not just
//! fail, on damaged unchecked structures (for example a variable-length
//! string's heap entry); a truncated or damaged file is then refused with
//! a clear message instead.
//!
//! Header, ASCII, then zero bytes up to 512:
//! ```text
//! silo seal 1
//! length 138550
//! crc32 1a2b3c4d
//! ```
//! `crc32` is the IEEE CRC-32 (as zlib's `crc32`) of bytes 512..length,
//! in lowercase hex.

use super::h5::USERBLOCK;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

const MAGIC: &str = "silo seal 1\n";

/// IEEE CRC-32 lookup table (reflected polynomial 0xEDB88320).
const TABLE: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = if c & 1 != 0 {
                0xEDB8_8320 ^ (c >> 1)
            } else {
                c >> 1
            };
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

/// Running CRC-32 over successive buffers (start with `!0`, finish with `!`).
fn crc32_update(mut c: u32, bytes: &[u8]) -> u32 {
    for &b in bytes {
        c = TABLE[((c ^ b as u32) & 0xff) as usize] ^ (c >> 8);
    }
    c
}

/// CRC-32 of `f` from `USERBLOCK` to its end, and the file length.
fn crc_after_userblock(f: &mut std::fs::File) -> std::io::Result<(u32, u64)> {
    f.seek(SeekFrom::Start(USERBLOCK as u64))?;
    let mut c = !0u32;
    let mut buf = vec![0u8; 1 << 20];
    let mut len = USERBLOCK as u64;
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            break;
        }
        c = crc32_update(c, &buf[..k]);
        len += k as u64;
    }
    Ok((!c, len))
}

/// Write the seal into the user block of a closed HDF5 file created with
/// a user block of `USERBLOCK` bytes.
pub fn seal(path: &Path) -> std::io::Result<()> {
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)?;
    let (crc, len) = crc_after_userblock(&mut f)?;
    let mut block = format!("{MAGIC}length {len}\ncrc32 {crc:08x}\n").into_bytes();
    block.resize(USERBLOCK, 0);
    f.seek(SeekFrom::Start(0))?;
    f.write_all(&block)
}

/// What the start of a file says about its seal.
pub enum Seal {
    /// No seal: not written by `write_checkpoint` (leave it to HDF5).
    Absent,
    /// Sealed, and the length and checksum match.
    Intact,
}

/// Check the seal, if the file has one; `Err` is the problem, one line.
pub fn check(path: &Path) -> Result<Seal, String> {
    let mut f = std::fs::File::open(path).map_err(|e| format!("cannot read: {e}"))?;
    let mut block = Vec::with_capacity(USERBLOCK);
    (&mut f)
        .take(USERBLOCK as u64)
        .read_to_end(&mut block)
        .map_err(|e| format!("cannot read: {e}"))?;
    if !block.starts_with(MAGIC.as_bytes()) {
        return Ok(Seal::Absent);
    }
    let damaged = || "damaged file: the seal in its first 512 bytes is unreadable".to_owned();
    let end = block.iter().position(|&b| b == 0).unwrap_or(block.len());
    if block.len() < USERBLOCK || block[end..].iter().any(|&b| b != 0) {
        return Err(damaged());
    }
    let text = std::str::from_utf8(&block[..end]).map_err(|_| damaged())?;
    let mut lines = text.lines().skip(1);
    let mut field = |name: &str| {
        lines
            .next()
            .and_then(|l| l.strip_prefix(name))
            .and_then(|l| l.strip_prefix(' '))
            .map(str::to_owned)
            .ok_or_else(damaged)
    };
    let stored_len: u64 = field("length")?.parse().map_err(|_| damaged())?;
    let stored_crc = u32::from_str_radix(&field("crc32")?, 16).map_err(|_| damaged())?;
    let (crc, len) = crc_after_userblock(&mut f).map_err(|e| format!("cannot read: {e}"))?;
    if len < stored_len {
        return Err(format!(
            "truncated file: {len} bytes, but {stored_len} were written"
        ));
    }
    let edited = "changed after it was written (after a deliberate edit, reseal it)";
    if len > stored_len {
        return Err(format!(
            "damaged file: {len} bytes, but {stored_len} were written: {edited}"
        ));
    }
    if crc != stored_crc {
        return Err(format!(
            "damaged file: CRC-32 {crc:08x} does not match the {stored_crc:08x} written: {edited}"
        ));
    }
    Ok(Seal::Intact)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_matches_the_standard_check_value() {
        // The CRC-32/ISO-HDLC check value of "123456789" (zlib's crc32).
        assert_eq!(!crc32_update(!0, b"123456789"), 0xCBF4_3926);
    }
}
