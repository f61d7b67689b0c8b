//! The decoder on arbitrary bytes: it must never panic, and whatever it
//! accepts must encode and decode back to the same message.

#![no_main]

use bytes::BytesMut;
use libfuzzer_sys::fuzz_target;
use octopus_bcvtb::{decode_line, encode, frame};

fuzz_target!(|data: &[u8]| {
    let mut buffer = BytesMut::from(data);
    while let Ok(Some(line)) = frame::next_line(&mut buffer, 4096) {
        if let Ok(decoded) = decode_line(&line) {
            let mut out = BytesMut::new();
            encode(&decoded.message, &mut out);
            let again = decode_line(&out[..out.len() - 1]).expect("an encoded message decodes");
            assert_eq!(again.message, decoded.message);
            assert_eq!(again.skipped, 0);
        }
    }
});
