"""``rotorcosim cache``: show, prune or clear the cache of unpacked FMUs (:mod:`orchestrator.fmu_cache`)."""

from __future__ import annotations

from orchestrator.checks import nonnegative_float


def register(sub):
    p = sub.add_parser(
        "cache",
        help="show, prune or clear the cache of unpacked FMUs",
        description="Every FMU is unpacked once per distinct archive into a content-addressed cache that all "
        "runs share. Without options, list it; --prune removes entries unused for --max-age-days and the "
        "least recently used beyond --max-gb; --clear removes everything.",
    )
    action = p.add_mutually_exclusive_group()
    action.add_argument("--prune", action="store_true", help="remove stale entries")
    action.add_argument("--clear", action="store_true", help="remove every entry")
    p.add_argument("--max-age-days", type=nonnegative_float, default=None, metavar="D",
                   help="with --prune: remove entries unused for D days (default 30)")
    p.add_argument("--max-gb", type=nonnegative_float, default=None, metavar="G",
                   help="with --prune: keep at most G GB (default 4)")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    from fmus.errors import RotorcosimError
    from orchestrator import fmu_cache

    if (args.max_age_days is not None or args.max_gb is not None) and not args.prune:
        raise RotorcosimError("--max-age-days and --max-gb go with --prune")
    if args.prune or args.clear:
        kw = {"everything": bool(args.clear)}
        if args.prune:
            # Entries used in the last hour stay (another run may be loading them); --clear takes all.
            if args.max_age_days is not None:
                kw["max_age_days"] = args.max_age_days
            if args.max_gb is not None:
                kw["max_bytes"] = int(args.max_gb * 1e9)
        out = fmu_cache.prune(**kw)
        out["summary"] = (f"{out['cache']}: removed {out['removed']} entries ({out['removed_bytes'] / 1e6:.1f} MB), "
                          f"kept {out['kept']} ({out['kept_bytes'] / 1e6:.1f} MB)")
        return out
    listed = fmu_cache.entries()
    total = sum(e["bytes"] for e in listed)
    lines = [f"{fmu_cache.cache_dir()}: {len(listed)} unpacked FMUs, {total / 1e6:.1f} MB"]
    lines += [f"  {e['path'].name}  {e['bytes'] / 1e6:8.1f} MB  {e['source'] or '?'}" for e in listed]
    return {"cache": str(fmu_cache.cache_dir()), "entries": len(listed), "bytes": total,
            "items": [{"path": str(e["path"]), "bytes": e["bytes"], "source": e["source"],
                       "last_used_unix_s": e["last_used_unix_s"]} for e in listed],
            "summary": "\n".join(lines)}
