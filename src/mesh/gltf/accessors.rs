//! Accessors: each one's component and element type checked against what its use takes, every
//! byte range checked against its buffer view before anything is read or allocated, sparse
//! substitution, and the decoding of components.

use super::{count, invalid, GltfError, Importer};
use gltf::json;
use gltf::json::accessor::{ComponentType, Type};
use gltf::json::validation::Checked;

impl<'a> Importer<'a> {
    pub(super) fn accessor(
        &self,
        index: usize,
        path: &str,
    ) -> Result<&'a json::Accessor, GltfError> {
        let root = self.root;
        root.accessors.get(index).ok_or_else(|| {
            invalid(
                path,
                format!(
                    "names accessor {index}, but the asset has {}",
                    count(root.accessors.len(), "accessor", "accessors")
                ),
            )
        })
    }

    /// The component type and element type of accessor `index`, checked to be one `accept`s
    /// with `N` components; `expected` describes those for the error.
    fn typed_accessor<const N: usize>(
        &self,
        index: usize,
        path: &str,
        expected: &str,
        accept: impl Fn(ComponentType, bool) -> bool,
    ) -> Result<(&'a json::Accessor, ComponentType), GltfError> {
        let accessor = self.accessor(index, path)?;
        let here = format!("accessors[{index}]");
        let Checked::Valid(json::accessor::GenericComponentType(component)) =
            accessor.component_type
        else {
            return Err(invalid(
                format!("{here}.componentType"),
                "is not a glTF component type (5120 BYTE, 5121 UNSIGNED_BYTE, 5122 SHORT, 5123 \
                 UNSIGNED_SHORT, 5125 UNSIGNED_INT or 5126 FLOAT)",
            ));
        };
        let Checked::Valid(ty) = accessor.type_ else {
            return Err(invalid(
                format!("{here}.type"),
                "is not a glTF accessor type (SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4)",
            ));
        };
        if ty.multiplicity() != N
            || matches!(ty, Type::Mat2)
            || !accept(component, accessor.normalized)
        {
            return Err(invalid(
                path,
                format!(
                    "expected {expected}; {here} is {}{} {}",
                    if accessor.normalized {
                        "normalized "
                    } else {
                        ""
                    },
                    type_name(ty),
                    component_name(component)
                ),
            ));
        }
        Ok((accessor, component))
    }

    /// The element bytes of an accessor (or of a sparse part) in buffer view `view`: element
    /// `i` starts at `i * stride` of the returned slice. Checks that `offset + stride·(count−1)
    /// + element` stays inside the view and the view inside its buffer.
    fn elements(
        &self,
        view: usize,
        offset: u64,
        count: u64,
        element: usize,
        packed: bool,
        path: &str,
    ) -> Result<(&[u8], usize), GltfError> {
        let vpath = format!("bufferViews[{view}]");
        let (view_bytes, byte_stride) = self.view_bytes(view, path)?;
        let length = view_bytes.len() as u64;

        let stride = match byte_stride {
            Some(s) if !packed => {
                if s < element {
                    return Err(invalid(
                        format!("{vpath}.byteStride"),
                        format!("is {s}, smaller than one element of {path} ({element} bytes)"),
                    ));
                }
                s
            }
            _ => element,
        };
        if count == 0 {
            return Ok((&[], stride));
        }
        let needed = (count - 1)
            .checked_mul(stride as u64)
            .and_then(|x| x.checked_add(element as u64))
            .and_then(|x| x.checked_add(offset));
        match needed {
            Some(needed) if needed <= length => Ok((
                view_bytes.get(offset as usize..).unwrap_or_default(),
                stride,
            )),
            _ => Err(invalid(
                path,
                format!(
                    "{count} elements of {element} bytes every {stride} from byte {offset} run \
                     past the end of {vpath} ({length} bytes)"
                ),
            )),
        }
    }

    /// Reads accessor `index` as `N` floats per element (normalized integers scaled to [0, 1]
    /// or [−1, 1]), sparse substitution included. Refuses non-finite values.
    pub(super) fn read_floats<const N: usize>(
        &self,
        index: usize,
        path: &str,
        expected: &str,
        accept: impl Fn(ComponentType, bool) -> bool,
        max_count: u64,
    ) -> Result<Vec<[f32; N]>, GltfError> {
        let (accessor, component) = self.typed_accessor::<N>(index, path, expected, accept)?;
        let normalized = accessor.normalized;
        let size = component.size();
        let read = |bytes: &[u8], stride: usize, i: usize| -> Option<[f32; N]> {
            let base = i.checked_mul(stride)?;
            let mut out = [0.0f32; N];
            for (k, o) in out.iter_mut().enumerate() {
                *o = scalar(
                    bytes.get(base + k * size..base + (k + 1) * size)?,
                    component,
                    normalized,
                );
            }
            Some(out)
        };
        let values = self.read_elements(index, size * N, max_count, path, [0.0; N], read)?;
        if let Some(i) = values.iter().position(|v| v.iter().any(|x| !x.is_finite())) {
            return Err(invalid(
                path,
                format!("element {i} is not finite (NaN or infinite)"),
            ));
        }
        Ok(values)
    }

    pub(super) fn read_indices(&self, index: usize, path: &str) -> Result<Vec<u32>, GltfError> {
        let is_index = |c: ComponentType, normalized: bool| {
            !normalized
                && matches!(
                    c,
                    ComponentType::U8 | ComponentType::U16 | ComponentType::U32
                )
        };
        let (_, component) = self.typed_accessor::<1>(
            index,
            path,
            "SCALAR UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT",
            is_index,
        )?;
        let size = component.size();
        let read = |bytes: &[u8], stride: usize, i: usize| -> Option<u32> {
            let at = i.checked_mul(stride)?;
            index_value(bytes.get(at..at + size)?, component)
        };
        // Indices are bounded by the triangle budget, already checked against their count.
        self.read_elements(index, size, u64::MAX, path, 0, read)
    }

    /// Element `i` of an accessor as read by `read(bytes, stride, i)`: from its buffer view
    /// (zeros without one), then the sparse substitutions.
    fn read_elements<T: Copy>(
        &self,
        index: usize,
        element: usize,
        max_count: u64,
        path: &str,
        zero: T,
        read: impl Fn(&[u8], usize, usize) -> Option<T>,
    ) -> Result<Vec<T>, GltfError> {
        let accessor = self.accessor(index, path)?;
        let here = format!("accessors[{index}]");
        let count = accessor.count.0;
        if count > max_count {
            return Err(GltfError::Limit(format!(
                "{path} ({here}): count {count} is more than the {max_count} vertices allowed"
            )));
        }
        let short = || invalid(&here, "a read ran past the checked range (internal error)");
        // Check the ranges before allocating: `count` elements are then known to be in the file.
        let dense = match accessor.buffer_view {
            Some(view) => Some(self.elements(
                view.value(),
                accessor.byte_offset.map_or(0, |o| o.0),
                count,
                element,
                false,
                &here,
            )?),
            None if accessor.sparse.is_none() => {
                // glTF would make it all zeros; as geometry that is only a way to make a tiny
                // file allocate a lot.
                return Err(invalid(
                    &here,
                    "has no bufferView (and is not sparse); all-zero accessors are not supported",
                ));
            }
            None => None,
        };
        let sparse = match &accessor.sparse {
            Some(s) => Some(self.sparse_parts(index, s, count, element)?),
            None => None,
        };
        let mut values: Vec<T> = match dense {
            Some((bytes, stride)) => (0..count as usize)
                .map(|i| read(bytes, stride, i).ok_or_else(short))
                .collect::<Result<_, _>>()?,
            None => vec![zero; usize::try_from(count).map_err(|_| short())?],
        };
        if let Some(((index_bytes, index_type), (value_bytes, value_stride))) = sparse {
            let isize = index_type.size();
            for j in 0..value_bytes.len() / value_stride.max(1) {
                let at = index_bytes
                    .get(j * isize..(j + 1) * isize)
                    .ok_or_else(short)?;
                let target = index_value(at, index_type).ok_or_else(short)? as usize;
                let slot = values.get_mut(target).ok_or_else(|| {
                    invalid(
                        format!("{here}.sparse.indices"),
                        format!("index {target} (element {j}) is out of range: the accessor has {count} elements"),
                    )
                })?;
                *slot = read(value_bytes, value_stride, j).ok_or_else(short)?;
            }
        }
        Ok(values)
    }

    /// The index and value byte ranges of a sparse accessor, checked; the value slice holds
    /// exactly `sparse.count` elements.
    #[allow(clippy::type_complexity)]
    fn sparse_parts(
        &self,
        index: usize,
        sparse: &json::accessor::sparse::Sparse,
        count: u64,
        element: usize,
    ) -> Result<((&[u8], ComponentType), (&[u8], usize)), GltfError> {
        let here = format!("accessors[{index}].sparse");
        let n = sparse.count.0;
        if n > count {
            return Err(invalid(
                format!("{here}.count"),
                format!("is {n}, more than the accessor's {count} elements"),
            ));
        }
        let Checked::Valid(json::accessor::IndexComponentType(index_type)) =
            sparse.indices.component_type
        else {
            return Err(invalid(
                format!("{here}.indices.componentType"),
                "expected 5121 UNSIGNED_BYTE, 5123 UNSIGNED_SHORT or 5125 UNSIGNED_INT",
            ));
        };
        let (index_bytes, _) = self.elements(
            sparse.indices.buffer_view.value(),
            sparse.indices.byte_offset.0,
            n,
            index_type.size(),
            true,
            &format!("{here}.indices"),
        )?;
        let (value_bytes, stride) = self.elements(
            sparse.values.buffer_view.value(),
            sparse.values.byte_offset.0,
            n,
            element,
            true,
            &format!("{here}.values"),
        )?;
        let value_bytes = value_bytes.get(..n as usize * element).unwrap_or_default();
        Ok(((index_bytes, index_type), (value_bytes, stride)))
    }
}

fn scalar(bytes: &[u8], component: ComponentType, normalized: bool) -> f32 {
    let b = |i: usize| bytes.get(i).copied().unwrap_or(0);
    let (value, scale) = match component {
        ComponentType::F32 => return f32::from_le_bytes([b(0), b(1), b(2), b(3)]),
        ComponentType::U8 => (f64::from(b(0)), 255.0),
        ComponentType::I8 => (f64::from(b(0) as i8), 127.0),
        ComponentType::U16 => (f64::from(u16::from_le_bytes([b(0), b(1)])), 65535.0),
        ComponentType::I16 => (f64::from(i16::from_le_bytes([b(0), b(1)])), 32767.0),
        ComponentType::U32 => (
            f64::from(u32::from_le_bytes([b(0), b(1), b(2), b(3)])),
            4294967295.0,
        ),
    };
    if normalized {
        (value / scale).max(-1.0) as f32
    } else {
        value as f32
    }
}

fn index_value(bytes: &[u8], component: ComponentType) -> Option<u32> {
    Some(match component {
        ComponentType::U8 => u32::from(*bytes.first()?),
        ComponentType::U16 => u32::from(u16::from_le_bytes(bytes.get(..2)?.try_into().ok()?)),
        ComponentType::U32 => u32::from_le_bytes(bytes.get(..4)?.try_into().ok()?),
        _ => return None,
    })
}

fn type_name(ty: Type) -> &'static str {
    match ty {
        Type::Scalar => "SCALAR",
        Type::Vec2 => "VEC2",
        Type::Vec3 => "VEC3",
        Type::Vec4 => "VEC4",
        Type::Mat2 => "MAT2",
        Type::Mat3 => "MAT3",
        Type::Mat4 => "MAT4",
    }
}

fn component_name(c: ComponentType) -> &'static str {
    match c {
        ComponentType::I8 => "BYTE",
        ComponentType::U8 => "UNSIGNED_BYTE",
        ComponentType::I16 => "SHORT",
        ComponentType::U16 => "UNSIGNED_SHORT",
        ComponentType::U32 => "UNSIGNED_INT",
        ComponentType::F32 => "FLOAT",
    }
}
