//! The length prefixes inside MCAP records, checked against the record that holds them before
//! the `mcap` crate parses it: its parser sets aside whatever a prefix claims (up to 4 GiB)
//! before reading a byte, so a few bytes of a damaged or hostile file could claim gigabytes.
//! Field layouts follow the MCAP specification (records whose fields are all fixed-size, and
//! message data, which runs to the record's end, need no check). The crate parses every record
//! of a summary section, whatever its opcode, so the header and attachment records are checked
//! too.

use mcap::records::op;

/// One field of a record, as laid out on disk.
#[derive(Clone, Copy)]
enum Field {
    /// Fixed-size integers, this many bytes in all.
    Fixed(usize),
    /// A `u32` byte length, then that many bytes (strings and byte arrays).
    Prefixed,
    /// A `u32` byte length, then pairs of prefixed strings filling it.
    StringMap,
}

/// Checks that every length prefix in the body of a record of `opcode` fits inside the body.
pub(crate) fn check_field_lengths(opcode: u8, body: &[u8]) -> Result<(), String> {
    use Field::*;
    let fields: &[Field] = match opcode {
        op::HEADER => &[Prefixed, Prefixed],
        op::SCHEMA => &[Fixed(2), Prefixed, Prefixed, Prefixed],
        op::CHANNEL => &[Fixed(4), Prefixed, Prefixed, StringMap],
        op::CHUNK => return check_chunk(body),
        op::CHUNK_INDEX => &[Fixed(32), Prefixed, Fixed(8), Prefixed, Fixed(16)],
        // The data has a u64 length, bounded by the crate; it slices the CRC (4 bytes) off the
        // end before reading that length, so a body without room for both panics.
        op::ATTACHMENT => &[Fixed(16), Prefixed, Prefixed, Fixed(12)],
        op::ATTACHMENT_INDEX => &[Fixed(40), Prefixed, Prefixed],
        op::STATISTICS => &[Fixed(42), Prefixed],
        op::METADATA => &[Prefixed, StringMap],
        op::METADATA_INDEX => &[Fixed(16), Prefixed],
        _ => return Ok(()),
    };
    let mut rest = body;
    for field in fields {
        rest = match field {
            Fixed(n) => rest.get(*n..).ok_or_else(|| {
                format!(
                    "record (opcode {opcode:#04x}) of {} bytes is too short",
                    body.len()
                )
            })?,
            Prefixed => prefixed(opcode, rest)?.1,
            StringMap => {
                let (mut pairs, after) = prefixed(opcode, rest)?;
                while !pairs.is_empty() {
                    pairs = prefixed(opcode, prefixed(opcode, pairs)?.1)?.1;
                }
                after
            }
        };
    }
    Ok(())
}

/// Splits a `u32`-length-prefixed field off the front of `bytes`: (field, the rest).
fn prefixed(opcode: u8, bytes: &[u8]) -> Result<(&[u8], &[u8]), String> {
    let (len, rest) = bytes
        .split_first_chunk::<4>()
        .ok_or_else(|| format!("record (opcode {opcode:#04x}) ends inside a length"))?;
    let len = u32::from_le_bytes(*len) as usize;
    if len > rest.len() {
        return Err(format!(
            "a field of a record (opcode {opcode:#04x}) claims {len} bytes; {} are left",
            rest.len()
        ));
    }
    Ok(rest.split_at(len))
}

/// Splits a `u64`-length-prefixed run of bytes off the front of `bytes`: (run, the rest).
/// `what` names the run in the error.
fn u64_prefixed(bytes: &[u8], what: impl Fn() -> String) -> Result<(&[u8], &[u8]), String> {
    let (len, rest) = bytes
        .split_first_chunk::<8>()
        .ok_or_else(|| format!("{} ends inside its length", what()))?;
    let len = u64::from_le_bytes(*len);
    usize::try_from(len)
        .ok()
        .filter(|&len| len <= rest.len())
        .map(|len| rest.split_at(len))
        .ok_or_else(|| format!("{} claims {len} bytes; {} are left", what(), rest.len()))
}

/// Checks a chunk's records length against its body and, in a chunk stored uncompressed, the
/// length of every record inside against what is left of the chunk: the `mcap` crate's reader
/// subtracts each one from the chunk's remaining size unchecked (mcap 0.26: an overflow panic,
/// or without overflow checks a chunk that runs on past its end). The records of a compressed
/// chunk are bounded by the reader against the decompressed size.
fn check_chunk(body: &[u8]) -> Result<(), String> {
    let after_fixed = body
        .get(28..)
        .ok_or_else(|| format!("chunk record of {} bytes is too short", body.len()))?;
    let (compression, rest) = prefixed(op::CHUNK, after_fixed)?;
    let (records, _) = u64_prefixed(rest, || "a chunk's records field".into())?;
    if compression.is_empty() {
        for_each_record(records, |_, _| Ok(())).map_err(|e| format!("in a chunk, {e}"))?;
    }
    Ok(())
}

/// Calls `each` with the opcode and body of every record laid end to end in `bytes` (opcode,
/// `u64` length, body); `Err` at the first that claims more than is left.
fn for_each_record(
    mut bytes: &[u8],
    mut each: impl FnMut(u8, &[u8]) -> Result<(), String>,
) -> Result<(), String> {
    while let Some((&opcode, after)) = bytes.split_first() {
        let (body, rest) = u64_prefixed(after, || format!("a record (opcode {opcode:#04x})"))?;
        each(opcode, body)?;
        bytes = rest;
    }
    Ok(())
}

/// Checks every record of the summary section, between the offset the footer gives and the
/// footer; `Err` when one claims more than it holds (or the footer is unreadable).
pub(crate) fn check_summary(file: &[u8]) -> Result<(), String> {
    const FOOTER_BYTES: usize = 1 + 8 + 20;
    let footer_at = file
        .len()
        .checked_sub(mcap::MAGIC.len() + FOOTER_BYTES)
        .ok_or("too short for a footer")?;
    let footer = &file[footer_at..footer_at + FOOTER_BYTES];
    if footer[0] != op::FOOTER {
        return Err("no footer record before the closing magic".into());
    }
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().expect("8 bytes"));
    if summary_start == 0 {
        return Ok(()); // no summary
    }
    let summary = usize::try_from(summary_start)
        .ok()
        .and_then(|start| file.get(start..footer_at))
        .ok_or_else(|| format!("the summary starts at {summary_start}, past the footer"))?;
    for_each_record(summary, check_field_lengths).map_err(|e| format!("in the summary, {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &str) -> Vec<u8> {
        let mut out = (s.len() as u32).to_le_bytes().to_vec();
        out.extend_from_slice(s.as_bytes());
        out
    }

    #[test]
    fn lengths_inside_the_record_pass_and_lengths_past_it_fail() {
        let mut schema = vec![1, 0];
        schema.extend(string("pkg/msg/T"));
        schema.extend(string("ros2msg"));
        schema.extend(string("int32 a"));
        assert_eq!(check_field_lengths(op::SCHEMA, &schema), Ok(()));
        // The data's length claims 4 GiB.
        let at = schema.len() - 4 - 7;
        schema[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(check_field_lengths(op::SCHEMA, &schema)
            .unwrap_err()
            .contains("4294967295"));

        let mut channel = vec![1, 0, 1, 0];
        channel.extend(string("/t"));
        channel.extend(string("cdr"));
        let pairs = [string("k"), string("v")].concat();
        channel.extend((pairs.len() as u32).to_le_bytes());
        channel.extend(&pairs);
        assert_eq!(check_field_lengths(op::CHANNEL, &channel), Ok(()));
        // A key inside the map claims more than the map holds.
        let key_at = channel.len() - pairs.len();
        channel[key_at..key_at + 4].copy_from_slice(&1000u32.to_le_bytes());
        assert!(check_field_lengths(op::CHANNEL, &channel).is_err());
        assert!(check_field_lengths(op::SCHEMA, &[1]).is_err(), "too short");
    }

    /// A chunk record's body around `records`, stored uncompressed.
    fn chunk(records: &[u8]) -> Vec<u8> {
        let mut body = vec![0; 28];
        body.extend(string(""));
        body.extend((records.len() as u64).to_le_bytes());
        body.extend(records);
        body
    }

    #[test]
    fn records_in_an_uncompressed_chunk_must_fit_in_it() {
        let mut message = vec![op::MESSAGE];
        message.extend(3u64.to_le_bytes());
        message.extend([1, 2, 3]);
        let two = [message.clone(), message.clone()].concat();
        assert_eq!(check_field_lengths(op::CHUNK, &chunk(&two)), Ok(()));
        // The second record claims one byte past the chunk's end; the records length, more
        // than the body holds.
        let mut over = two.clone();
        over[message.len() + 1] = 4;
        let err = check_field_lengths(op::CHUNK, &chunk(&over)).unwrap_err();
        assert!(err.contains("claims 4 bytes; 3 are left"), "{err}");
        let mut short = chunk(&two);
        short.truncate(short.len() - 1);
        assert!(check_field_lengths(op::CHUNK, &short).is_err());
        // A compressed chunk's records are the compressor's bytes, not records.
        let mut zstd = vec![0; 28];
        zstd.extend(string("zstd"));
        zstd.extend(4u64.to_le_bytes());
        zstd.extend([0xff; 4]);
        assert_eq!(check_field_lengths(op::CHUNK, &zstd), Ok(()));
    }

    #[test]
    fn header_and_attachment_strings_are_checked() {
        let header = [string("ros2"), string("itx")].concat();
        assert_eq!(check_field_lengths(op::HEADER, &header), Ok(()));
        let mut huge = header.clone();
        huge[..4].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(check_field_lengths(op::HEADER, &huge).is_err());

        let mut attachment = vec![0; 16];
        attachment.extend([string("a.txt"), string("text/plain")].concat());
        attachment.extend(1u64.to_le_bytes());
        attachment.push(b'x');
        attachment.extend(0u32.to_le_bytes());
        assert_eq!(check_field_lengths(op::ATTACHMENT, &attachment), Ok(()));
        assert!(mcap::parse_record(op::ATTACHMENT, &attachment).is_ok());
        // Cut two bytes after the data length: no room for the CRC.
        let cut = &attachment[..attachment.len() - 3];
        assert!(check_field_lengths(op::ATTACHMENT, cut).is_err());
        // What the check spares the reader (mcap 0.26: a slice from past the end).
        assert!(std::panic::catch_unwind(|| mcap::parse_record(op::ATTACHMENT, cut)).is_err());
    }
}
