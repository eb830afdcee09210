//! The pipe protocol between the server and its render workers.
//!
//! A message is `MAGIC`, a little-endian `u32` header length, the header (JSON: a [`Request`]
//! or a [`Reply`]), a `u32` blob count, then each blob as a `u64` length and its bytes. Blobs
//! carry the binary parts (PNGs, asset bytes) without base64. Every length is checked against
//! a budget before anything is allocated, so a corrupt stream is an error, never a huge
//! allocation; the magic makes stray output on the worker's stdout a protocol error at once.

use crate::metrics::Metrics;
use serde::{Deserialize, Serialize};
use std::io::{Read, Write};
use tokio::io::{AsyncRead, AsyncReadExt, AsyncWrite, AsyncWriteExt};

pub const MAGIC: [u8; 4] = *b"SLW1";
/// Blobs a message may carry (a scene's assets, plus a PNG).
pub const MAX_BLOBS: usize = 1024;

#[derive(Debug, thiserror::Error)]
pub enum ProtocolError {
    #[error("pipe I/O: {0}")]
    Io(#[from] std::io::Error),
    #[error("bad magic {0:?}: the stream is not a shadelab worker message")]
    BadMagic([u8; 4]),
    #[error("a message of {0} bytes exceeds the budget of {1} bytes")]
    TooLarge(u64, u64),
    #[error("{0} blobs exceed the limit of {MAX_BLOBS}")]
    TooManyBlobs(u32),
    #[error("malformed header: {0}")]
    Header(#[from] serde_json::Error),
}

/// A decoded message: the JSON header and the blobs.
#[derive(Debug, Default, PartialEq)]
pub struct Message {
    pub header: Vec<u8>,
    pub blobs: Vec<Vec<u8>>,
}

impl Message {
    pub fn new<T: Serialize>(header: &T, blobs: Vec<Vec<u8>>) -> Self {
        // Headers are plain structs of strings and numbers: serialising cannot fail.
        let header = serde_json::to_vec(header).unwrap_or_default();
        Self { header, blobs }
    }

    pub fn header<T: for<'de> Deserialize<'de>>(&self) -> Result<T, ProtocolError> {
        Ok(serde_json::from_slice(&self.header)?)
    }

    fn encoded_len(&self) -> usize {
        12 + self.header.len() + self.blobs.iter().map(|b| 8 + b.len()).sum::<usize>()
    }

    /// The whole message as bytes.
    pub fn encode(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.encoded_len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&(self.header.len() as u32).to_le_bytes());
        out.extend_from_slice(&self.header);
        out.extend_from_slice(&(self.blobs.len() as u32).to_le_bytes());
        for blob in &self.blobs {
            out.extend_from_slice(&(blob.len() as u64).to_le_bytes());
            out.extend_from_slice(blob);
        }
        out
    }
}

/// What a texture or mesh upload claims to be, from its `Content-Type`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AssetKind {
    Png,
    Jpeg,
    GltfJson,
    GltfBinary,
}

impl AssetKind {
    pub fn from_mime(mime: &str) -> Option<Self> {
        use crate::scene::source::{GLTF_BINARY_MIME, GLTF_JSON_MIME, JPEG_MIME, PNG_MIME};
        [
            (PNG_MIME, AssetKind::Png),
            (JPEG_MIME, AssetKind::Jpeg),
            // The type browsers and some tools still send for JPEG.
            ("image/jpg", AssetKind::Jpeg),
            (GLTF_JSON_MIME, AssetKind::GltfJson),
            (GLTF_BINARY_MIME, AssetKind::GltfBinary),
        ]
        .into_iter()
        .find(|(m, _)| m.eq_ignore_ascii_case(mime))
        .map(|(_, k)| k)
    }

    pub fn mime(self) -> &'static str {
        use crate::scene::source::{GLTF_BINARY_MIME, GLTF_JSON_MIME, JPEG_MIME, PNG_MIME};
        match self {
            AssetKind::Png => PNG_MIME,
            AssetKind::Jpeg => JPEG_MIME,
            AssetKind::GltfJson => GLTF_JSON_MIME,
            AssetKind::GltfBinary => GLTF_BINARY_MIME,
        }
    }
}

/// Server → worker. `scene` is canonical JSON of a scene the server has validated; `assets`
/// names the first blobs (the bytes of each `asset:` source the scene uses, looked up by the
/// server: a worker reads no file and fetches nothing).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Request {
    /// Blobs: the assets. Reply: [`Reply::Image`].
    Render { scene: String, assets: Vec<String> },
    /// The f64 ground truth. Blobs: the assets. Reply: [`Reply::Image`].
    Reference { scene: String, assets: Vec<String> },
    /// Blobs: the assets, then the PNG to compare. Reply: [`Reply::Compared`].
    Compare { scene: String, assets: Vec<String> },
    /// Decodes an upload fully, under the worker's limits. Blob 0: the bytes.
    CheckAsset { kind: AssetKind },
    /// The f64 ground truth at one pixel, term by term (`crate::reference::explain`). Blobs:
    /// the assets. Reply: [`Reply::Explained`].
    Explain {
        scene: String,
        assets: Vec<String>,
        x: u32,
        y: u32,
    },
}

impl Request {
    /// The name used in metrics and logs.
    pub fn kind(&self) -> &'static str {
        match self {
            Request::Render { .. } => "render",
            Request::Reference { .. } => "reference",
            Request::Compare { .. } => "compare",
            Request::CheckAsset { .. } => "check_asset",
            Request::Explain { .. } => "explain",
        }
    }
}

/// One problem, at a JSON path; shader diagnostics add a line and column.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Detail {
    pub path: String,
    pub message: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub line: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<u32>,
}

impl Detail {
    pub fn new(path: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            message: message.into(),
            line: None,
            column: None,
        }
    }
}

/// Worker → server.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case")]
pub enum Reply {
    /// Sent once at start-up, when the device is open.
    Ready { adapter: String, pid: u32 },
    /// Blob 0: the PNG. `warnings`: what the render met but drew anyway (a glTF's skipped
    /// primitives, ignored extensions), each at its JSON path.
    Image {
        render_ms: f64,
        #[serde(default)]
        warnings: Vec<crate::scene::SceneError>,
        /// What `"auto"` drew, as the `x-auto` header's JSON; empty without auto.
        #[serde(default)]
        auto: String,
        /// Auto's choice was drawn without its check (it ran out of time or could not run):
        /// the server does not cache this render, so a later request checks again.
        #[serde(default)]
        unchecked: bool,
    },
    /// Blob 0: the server's render (PNG); blob 1: the diff heatmap (PNG).
    Compared { render_ms: f64, metrics: Metrics },
    /// The upload decoded; `summary` says what it is ("PNG 256×256").
    AssetChecked {
        summary: String,
        /// What importing a glTF upload skipped or ignored, one sentence each.
        #[serde(default)]
        warnings: Vec<String>,
    },
    /// The pixel's explanation, as `POST /api/explain` answers it.
    Explained {
        render_ms: f64,
        explanation: serde_json::Value,
    },
    /// The request failed. `bad_input`: the input's fault (a 4xx), else the renderer's. `fatal`:
    /// the worker exits after this reply (its device may be unusable) and must be replaced.
    Failed {
        bad_input: bool,
        error: String,
        details: Vec<Detail>,
        fatal: bool,
    },
}

fn check_len(len: u64, used: &mut u64, budget: u64) -> Result<usize, ProtocolError> {
    *used = used.saturating_add(len);
    if *used > budget {
        return Err(ProtocolError::TooLarge(*used, budget));
    }
    usize::try_from(len).map_err(|_| ProtocolError::TooLarge(len, budget))
}

/// Reads exactly `len` bytes, growing the buffer as data arrives rather than trusting `len`.
fn read_vec<R: Read>(r: &mut R, len: usize) -> Result<Vec<u8>, ProtocolError> {
    let mut out = Vec::with_capacity(len.min(1 << 20));
    let got = r.take(len as u64).read_to_end(&mut out)?;
    if got != len {
        return Err(std::io::Error::from(std::io::ErrorKind::UnexpectedEof).into());
    }
    Ok(out)
}

/// Reads one message; `Ok(None)` on a clean end of stream before its first byte.
pub fn read_message<R: Read>(r: &mut R, budget: u64) -> Result<Option<Message>, ProtocolError> {
    let mut magic = [0u8; 4];
    let mut filled = 0;
    while filled < 4 {
        match r.read(&mut magic[filled..]) {
            Ok(0) if filled == 0 => return Ok(None),
            Ok(0) => return Err(std::io::Error::from(std::io::ErrorKind::UnexpectedEof).into()),
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e.into()),
        }
    }
    if magic != MAGIC {
        return Err(ProtocolError::BadMagic(magic));
    }
    let mut used = 0u64;
    let mut u32_buf = [0u8; 4];
    r.read_exact(&mut u32_buf)?;
    let header_len = check_len(u32::from_le_bytes(u32_buf) as u64, &mut used, budget)?;
    let header = read_vec(r, header_len)?;
    r.read_exact(&mut u32_buf)?;
    let count = u32::from_le_bytes(u32_buf);
    if count as usize > MAX_BLOBS {
        return Err(ProtocolError::TooManyBlobs(count));
    }
    let mut blobs = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let mut u64_buf = [0u8; 8];
        r.read_exact(&mut u64_buf)?;
        let len = check_len(u64::from_le_bytes(u64_buf), &mut used, budget)?;
        blobs.push(read_vec(r, len)?);
    }
    Ok(Some(Message { header, blobs }))
}

pub fn write_message<W: Write>(w: &mut W, message: &Message) -> Result<(), ProtocolError> {
    w.write_all(&message.encode())?;
    w.flush()?;
    Ok(())
}

async fn read_vec_async<R: AsyncRead + Unpin>(
    r: &mut R,
    len: usize,
) -> Result<Vec<u8>, ProtocolError> {
    let mut out = Vec::with_capacity(len.min(1 << 20));
    let got = (&mut *r).take(len as u64).read_to_end(&mut out).await?;
    if got != len {
        return Err(std::io::Error::from(std::io::ErrorKind::UnexpectedEof).into());
    }
    Ok(out)
}

/// [`read_message`] for the server's side of the pipe; an end of stream is an error here
/// (the server only reads when it expects a reply).
pub async fn read_message_async<R: AsyncRead + Unpin>(
    r: &mut R,
    budget: u64,
) -> Result<Message, ProtocolError> {
    let mut magic = [0u8; 4];
    r.read_exact(&mut magic).await?;
    if magic != MAGIC {
        return Err(ProtocolError::BadMagic(magic));
    }
    let mut used = 0u64;
    let header_len = check_len(r.read_u32_le().await? as u64, &mut used, budget)?;
    let header = read_vec_async(r, header_len).await?;
    let count = r.read_u32_le().await?;
    if count as usize > MAX_BLOBS {
        return Err(ProtocolError::TooManyBlobs(count));
    }
    let mut blobs = Vec::with_capacity(count as usize);
    for _ in 0..count {
        let len = check_len(r.read_u64_le().await?, &mut used, budget)?;
        blobs.push(read_vec_async(r, len).await?);
    }
    Ok(Message { header, blobs })
}

pub async fn write_message_async<W: AsyncWrite + Unpin>(
    w: &mut W,
    message: &Message,
) -> Result<(), ProtocolError> {
    w.write_all(&message.encode()).await?;
    w.flush().await?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_round_trip() {
        let request = Request::Compare {
            scene: "{}".into(),
            assets: vec!["asset:abcdefgh".into()],
        };
        let m = Message::new(&request, vec![vec![1, 2, 3], vec![]]);
        let bytes = m.encode();
        let back = read_message(&mut bytes.as_slice(), 1 << 20)
            .unwrap()
            .unwrap();
        assert_eq!(back, m);
        assert_eq!(back.header::<Request>().unwrap(), request);
        let mut rest: &[u8] = &[];
        assert!(read_message(&mut rest, 1 << 20).unwrap().is_none());
    }

    #[test]
    fn lengths_are_checked_before_allocating() {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let err = read_message(&mut bytes.as_slice(), 1 << 20).unwrap_err();
        assert!(matches!(err, ProtocolError::TooLarge(..)), "{err}");
        let err = read_message(&mut b"hello world!".as_slice(), 1 << 20).unwrap_err();
        assert!(matches!(err, ProtocolError::BadMagic(_)), "{err}");
        // A truncated blob is an error, not a short read.
        let m = Message::new(
            &Reply::Image {
                render_ms: 1.0,
                warnings: vec![],
                auto: String::new(),
                unchecked: false,
            },
            vec![vec![7; 100]],
        );
        let bytes = m.encode();
        let err = read_message(&mut &bytes[..bytes.len() - 1], 1 << 20).unwrap_err();
        assert!(matches!(err, ProtocolError::Io(_)), "{err}");
    }

    #[test]
    fn the_async_reader_agrees() {
        let m = Message::new(
            &Reply::Image {
                render_ms: 2.5,
                warnings: vec![],
                auto: String::new(),
                unchecked: false,
            },
            vec![vec![9; 5000]],
        );
        let bytes = m.encode();
        let rt = tokio::runtime::Builder::new_current_thread()
            .build()
            .unwrap();
        let back = rt
            .block_on(read_message_async(&mut bytes.as_slice(), 1 << 20))
            .unwrap();
        assert_eq!(back, m);
    }
}
