"""ashade batches on a Ray cluster: an actor pool, each actor holding one ashade.Renderer.

    import ashade.ray
    records = ashade.ray.run("manifest.jsonl", out="out", actors=4)

The manifest's items are dealt to the actors in chunks as they free up; each actor appends
its records to its own file under `out` (a shared file system on a multi-node cluster), and
the files are merged at the end, checking that every item is recorded once. Items an earlier
run finished (recorded ok, files present) are skipped, as by `ashade batch`. Each actor asks
Ray for `num_gpus` (default: 1 where the cluster has a GPU per actor, else 0), so GPU nodes
are used where present. Ray is an optional extra: `pip install ./python[ray]`.
"""

import os

import ashade


def run(manifest, out="batch-out", actors=2, num_gpus=None, chunk=4, records=None):
    """Renders `manifest` on `actors` Ray actors; gives the records (dicts, item order), also
    written to `records` (default out/records.jsonl)."""
    import ray  # the optional extra

    if not ray.is_initialized():
        ray.init()
    manifest, out = os.path.abspath(manifest), os.path.abspath(out)
    n = len(ashade.manifest_items(manifest))
    if num_gpus is None:
        num_gpus = 1 if ray.cluster_resources().get("GPU", 0) >= actors else 0

    @ray.remote(num_gpus=num_gpus)
    class Worker:
        def __init__(self, k):
            self.renderer = ashade.Renderer()
            self.records = os.path.join(out, f"records-ray-{k}.jsonl")

        def run(self, items):
            return self.renderer.batch(manifest, out=out, records=self.records, items=items)

    workers = [Worker.remote(k) for k in range(actors)]
    pool = ray.util.ActorPool(workers)
    chunks = [list(range(i, min(i + chunk, n))) for i in range(0, n, chunk)]
    for _ in pool.map_unordered(lambda w, items: w.run.remote(items), chunks):
        pass
    files = [os.path.join(out, f"records-ray-{k}.jsonl") for k in range(actors)]
    files = [f for f in files if os.path.exists(f)]
    return ashade.merge_records(manifest, files, records or os.path.join(out, "records.jsonl"))
