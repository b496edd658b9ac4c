//! Near misses: the scene's label a misheard or misspelt class name is closest to ("cupz" ->
//! "cup"), for `refexp.clarify`'s "Do you mean ...?".

/// The label among `keys` nearest to `word` by edit distance, when it is close (at most a
/// third of the word's letters differ, and at most two).
pub fn closest_label<'a>(word: &str, keys: &[&'a str]) -> Option<&'a str> {
    let limit = (word.chars().count() / 3).min(2);
    keys.iter()
        .map(|k| (edit_distance(word, k), *k))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, k)| (*d, k.len()))
        .map(|(_, k)| k)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.iter().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb))
                .min(prev[j + 1] + 1)
                .min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
