"""``hvio train vocabulary``: the bag-of-words vocabulary of loop closure's place recognition."""

from __future__ import annotations

import json
from pathlib import Path

from hybrid_vio.cli.args import int_in, path_arg


def register_train(kinds) -> None:
    from hybrid_vio.loop.vocabulary import VocabularyParams

    d = VocabularyParams()  # one set of defaults
    p = kinds.add_parser("vocabulary", help="train the place-recognition vocabulary (ORB bag of words)")
    p.add_argument(
        "--images",
        required=True,
        nargs="+",
        type=path_arg,
        help="image files or folders (searched recursively): simulator sequences, UODD, EuRoC, ...",
    )
    p.add_argument("--out", required=True, type=path_arg, help="vocabulary file (.bow); provenance beside it (.bow.json)")
    p.add_argument("--branching", type=int_in(2, 64), default=d.branching, help="children per node (k)")
    p.add_argument("--levels", type=int_in(1, 8), default=d.levels, help="depth of the tree (at most k^levels words)")
    p.add_argument("--iterations", type=int_in(1, 100), default=d.iterations, help="k-majority iterations per node")
    p.add_argument("--seed", type=int_in(0), default=d.seed, help="k-means++ seeding")
    p.add_argument("--orb-features", type=int_in(50), default=d.orb_features, help="ORB corners per image (the loop database's)")
    p.add_argument("--max-per-source", type=int_in(1), default=400, help="images taken evenly from each --images entry")
    p.set_defaults(handler=run_train_vocabulary)


def run_train_vocabulary(args) -> int:
    from hybrid_vio.loop.vocabulary import VocabularyParams, train_vocabulary

    params = VocabularyParams(args.branching, args.levels, args.iterations, args.seed, args.orb_features)
    command = " ".join(
        [
            "hvio train vocabulary --images",
            *map(str, args.images),
            "--out",
            str(args.out),
            f"--branching {args.branching} --levels {args.levels} --iterations {args.iterations}",
            f"--seed {args.seed} --orb-features {args.orb_features} --max-per-source {args.max_per_source}",
        ]
    )
    provenance = train_vocabulary([Path(p) for p in args.images], Path(args.out), params, args.max_per_source, command=command)
    print(json.dumps({"vocabulary": provenance["vocabulary"], "sources": provenance["sources"]}, indent=1))
    return 0
