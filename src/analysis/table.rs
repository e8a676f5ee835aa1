//! Plain-text tables: columns padded to their widest cell, for the
//! reports that are read in a terminal and diffed in a repository.

/// The header and the rows, each column padded to its widest cell, two
/// spaces apart, trailing blanks cut; a row shorter than the header leaves
/// its last columns empty.
pub fn aligned<S: AsRef<str>>(head: &[S], rows: &[Vec<String>]) -> String {
    let width: Vec<usize> = (0..head.len())
        .map(|k| {
            rows.iter()
                .filter_map(|r| r.get(k).map(String::len))
                .chain([head[k].as_ref().len()])
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &mut dyn Iterator<Item = &str>| {
        let mut l = String::new();
        for (k, x) in cells.enumerate() {
            l.push_str(&format!(
                "{x:<w$}  ",
                w = width.get(k).copied().unwrap_or(0)
            ));
        }
        l.trim_end().to_string() + "\n"
    };
    let mut s = line(&mut head.iter().map(AsRef::as_ref));
    for r in rows {
        s.push_str(&line(&mut r.iter().map(String::as_str)));
    }
    s
}

#[cfg(test)]
mod tests {
    #[test]
    fn columns_line_up_on_the_widest_cell() {
        let t = super::aligned(
            &["a", "bb"],
            &[
                vec!["long".into(), "x".into()],
                vec!["s".into(), "yyy".into()],
            ],
        );
        assert_eq!(t, "a     bb\nlong  x\ns     yyy\n");
    }
}
