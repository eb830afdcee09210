//! `#scene=` links (`../shared/spec/interfaces.md`): a scene's JSON text, raw-DEFLATEd (RFC
//! 1951) and base64url-encoded without padding, in the URL's fragment. The page writes and reads
//! them (`static/share.js`, with the browser's own compression streams); the server reads them
//! for `GET /api/render.png?scene=…`, the first picture of a link (docs/server.md).

use std::io::Read as _;

/// Why a payload is not a scene's text; the words are the page's (`static/share.js`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LinkError {
    #[error("the #scene= link is not valid base64url")]
    NotBase64,
    #[error("the #scene= link is damaged (it does not inflate to UTF-8 text)")]
    Damaged,
    #[error("the #scene= link's scene is over {0} bytes")]
    TooLarge(usize),
}

/// The JSON text a link's payload carries, at most `max_bytes` of it (inflating stops there: a
/// small payload can inflate to gigabytes). Padding is accepted, as the page's decoder does.
pub fn decode_payload(payload: &str, max_bytes: usize) -> Result<String, LinkError> {
    use base64::engine::{general_purpose, DecodePaddingMode, GeneralPurpose};
    const URL_SAFE_ANY_PADDING: GeneralPurpose = GeneralPurpose::new(
        &base64::alphabet::URL_SAFE,
        general_purpose::NO_PAD.with_decode_padding_mode(DecodePaddingMode::Indifferent),
    );
    let deflated =
        base64::Engine::decode(&URL_SAFE_ANY_PADDING, payload).map_err(|_| LinkError::NotBase64)?;
    let mut text = Vec::new();
    flate2::read::DeflateDecoder::new(deflated.as_slice())
        .take(max_bytes as u64 + 1)
        .read_to_end(&mut text)
        .map_err(|_| LinkError::Damaged)?;
    if text.len() > max_bytes {
        return Err(LinkError::TooLarge(max_bytes));
    }
    String::from_utf8(text).map_err(|_| LinkError::Damaged)
}

/// A link's payload for `text`: what the page writes after `#scene=` (`static/share.js` does it
/// with the browser's compression streams; this is the same format, for Rust callers).
pub fn encode_payload(text: &[u8]) -> String {
    use std::io::Write as _;
    let mut deflate =
        flate2::write::DeflateEncoder::new(Vec::new(), flate2::Compression::default());
    // Writing to a Vec cannot fail.
    deflate.write_all(text).expect("deflating into memory");
    base64::Engine::encode(
        &base64::engine::general_purpose::URL_SAFE_NO_PAD,
        deflate.finish().expect("deflating into memory"),
    )
}

#[cfg(test)]
mod tests {
    use super::encode_payload as payload;
    use super::*;

    #[test]
    fn a_payload_gives_back_its_text_and_damage_is_named() {
        let text = r#"{"name":"a link"}"#;
        assert_eq!(
            decode_payload(&payload(text.as_bytes()), 1000),
            Ok(text.into())
        );
        let padded = format!("{}==", payload(text.as_bytes()));
        assert_eq!(decode_payload(&padded, 1000), Ok(text.into()));
        // Controls: each way a payload can be wrong.
        assert_eq!(decode_payload("a+b/", 1000), Err(LinkError::NotBase64));
        // 0xff 0xff 0xff: a final block of the reserved type 3.
        assert_eq!(decode_payload("____", 1000), Err(LinkError::Damaged));
        assert_eq!(
            decode_payload(&payload(&[0xff, 0xfe]), 1000),
            Err(LinkError::Damaged)
        );
        let big = payload(&vec![b' '; 10_000]);
        assert!(big.len() < 100, "{}", big.len());
        assert_eq!(decode_payload(&big, 9_999), Err(LinkError::TooLarge(9_999)));
        assert_eq!(decode_payload(&big, 10_000).map(|t| t.len()), Ok(10_000));
    }
}
