//! Property tests: predicted ranks are permutations, metrics stay in range,
//! splits partition the examples.

use prefgrasp_model::metrics::{kendall_tau, predicted_ranks};
use prefgrasp_model::prelude::*;
use proptest::prelude::*;

fn is_permutation(r: &[u32]) -> bool {
    let mut s = r.to_vec();
    s.sort_unstable();
    s.iter().enumerate().all(|(i, &v)| v as usize == i + 1)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn reranking_is_a_permutation(outputs in prop::collection::vec(prop_oneof![-1e6..1e6f64, Just(0.0), Just(1.0)], 2..8)) {
        let r = predicted_ranks(&outputs);
        prop_assert!(is_permutation(&r));
        // lower output = better rank
        for i in 0..outputs.len() {
            for j in 0..outputs.len() {
                if outputs[i] < outputs[j] {
                    prop_assert!(r[i] < r[j]);
                }
            }
        }
        prop_assert!((kendall_tau(&r, &r) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn model_predictions_are_permutations(
        seed in 0u64..1000,
        k in 2usize..5,
        m in 1usize..4,
        scale in 0.1f64..100.0,
    ) {
        let model = PreferenceModel::new(k, m, &[5], seed).unwrap();
        let x: Vec<f64> = (0..k * m).map(|i| ((i as f64 + seed as f64) * 0.37).sin() * scale).collect();
        let r = model.rank(&x).unwrap();
        prop_assert!(is_permutation(&r.ranks));
        prop_assert_eq!(r.order().len(), k);
        prop_assert_eq!(r.order()[0], r.most_preferred());
    }

    #[test]
    fn metrics_are_in_range(seed in 0u64..500, n in 1usize..40) {
        let data = prefgrasp_model::synthetic::LinearUtilityProblem::default()
            .examples(n)
            .random_rank(0.5)
            .generate(seed)
            .unwrap();
        let m = PreferenceModel::new(3, 5, &[4], seed).unwrap().evaluate(&data).unwrap();
        for v in [m.accuracy, m.least_preferred_accuracy, m.top1_accuracy] {
            prop_assert!((0.0..=1.0).contains(&v));
        }
        prop_assert!(m.accuracy <= m.least_preferred_accuracy + 1e-12);
        prop_assert!(m.accuracy <= m.top1_accuracy + 1e-12);
        prop_assert!((-1.0..=1.0).contains(&m.kendall_tau));
        prop_assert!(m.rms_rank_error >= 0.0);
        prop_assert_eq!(m.examples, n);
    }

    #[test]
    fn splits_partition_the_examples(seed in 0u64..500, n in 0usize..200, by_group in any::<bool>()) {
        let data = prefgrasp_model::synthetic::LinearUtilityProblem::default().examples(n).generate(seed).unwrap();
        let s = if by_group {
            data.split_by_group(GroupBy::Subject, SplitFractions::default(), seed)
        } else {
            data.split(SplitFractions::default(), seed)
        };
        let mut all: Vec<usize> = s.train.iter().chain(&s.validation).chain(&s.test).copied().collect();
        all.sort_unstable();
        prop_assert_eq!(all, (0..n).collect::<Vec<_>>());
    }

    /// The command-grouped splits on random data: random commands (within
    /// random tasks) and subjects, a random subset of the examples. No
    /// command is on both sides of a training / validation split or in two
    /// folds, nothing outside the subset appears, and every example of the
    /// subset is placed exactly once.
    #[test]
    fn grouped_splits_keep_every_command_on_one_side(
        seed in 0u64..10_000,
        n in 4usize..240,
        commands in 2u32..30,
        tasks in 1u32..4,
        keep in 0.3f64..1.0,
        share in 0.05f64..0.95,
        k in 2usize..7,
    ) {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let mut data = RankingDataset::new(3, 2).unwrap();
        for _ in 0..n {
            let f: Vec<f64> = (0..6).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut r = vec![1u32, 2, 3];
            r.rotate_left(rng.random_range(0..3));
            let g = GroupKey::new(rng.random_range(0..20), rng.random_range(0..commands), rng.random_range(0..tasks));
            data.push(&f, &r, g).unwrap();
        }
        let subset: Vec<usize> = (0..n).filter(|_| rng.random::<f64>() < keep).collect();
        let command = |i: usize| GroupBy::Command.group_of(&data.groups()[i]);
        let groups: std::collections::BTreeSet<_> = subset.iter().map(|&i| command(i)).collect();
        match data.split_groups(&subset, GroupBy::Command, share, seed) {
            Ok((train, val)) => {
                prop_assert!(groups.len() >= 2);
                let a: std::collections::BTreeSet<_> = train.iter().map(|&i| command(i)).collect();
                let b: std::collections::BTreeSet<_> = val.iter().map(|&i| command(i)).collect();
                prop_assert!(a.is_disjoint(&b), "a command on both sides");
                prop_assert!(!train.is_empty() && !val.is_empty());
                let mut all: Vec<usize> = train.iter().chain(&val).copied().collect();
                all.sort_unstable();
                prop_assert_eq!(&all, &subset);
            }
            Err(_) => prop_assert!(groups.len() < 2),
        }
        match data.group_folds(&subset, GroupBy::Command, k, seed) {
            Ok(folds) => {
                prop_assert_eq!(folds.len(), k);
                let sets: Vec<std::collections::BTreeSet<_>> = folds
                    .iter()
                    .map(|f| f.iter().map(|&i| command(i)).collect())
                    .collect();
                for x in 0..k {
                    prop_assert!(!folds[x].is_empty());
                    for y in x + 1..k {
                        prop_assert!(sets[x].is_disjoint(&sets[y]), "a command in two folds");
                    }
                }
                let mut all: Vec<usize> = folds.concat();
                all.sort_unstable();
                prop_assert_eq!(&all, &subset);
            }
            Err(_) => prop_assert!(groups.len() < k),
        }
    }
}
