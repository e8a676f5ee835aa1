#!/usr/bin/env python3
"""Write a schema-1 copy of a schema-2 (or 3, without /settling) silo checkpoint, so that builds
before schema 2 (e.g. 09cff6d, issue 16's reference) can be timed on a bed
that has flowed: schema 2 only moved the recirculation state from YAML text
at /rng/state to the /discharge group (PCG state as four u64). The seal in
the user block is renewed. Needs h5py (apt-get install python3-h5py).

    tools/checkpoint-to-v1.py run/checkpoint.h5 old.h5
"""
import shutil, sys, zlib
import h5py, numpy as np
if len(sys.argv) != 3:
    sys.exit(__doc__)
src, dst = sys.argv[1], sys.argv[2]
with h5py.File(src, 'r') as f:
    if f.attrs.get('schema') != 'silo-checkpoint' or f.attrs.get('schema_version') not in (2, 3):
        sys.exit(f"{src}: not a silo checkpoint of schema version 2 or 3")
    if 'settling' in f:
        sys.exit(f"{src}: a pack still settling (/settling), which schema 1 cannot hold")
shutil.copyfile(src, dst)
f = h5py.File(dst, 'r+')
d = f['discharge']
w = [int(x) for x in d['pcg64'][:]]
queue = [int(x) for x in d['queue'][:]]
state = (w[0] << 64) | w[1]
inc = (w[2] << 64) | w[3]
q = '[]' if not queue else '\n' + ''.join(f'- {x}\n' for x in queue).rstrip('\n')
text = (f"period: {float(d.attrs['period'])!r}\nnext_due: {float(d.attrs['next_removal_time'])!r}\n"
        f"removed: {int(d.attrs['removed'])}\ninserted: {int(d.attrs['inserted'])}\nqueue: {q}\n"
        f"rng:\n  state: {state}\n  increment: {inc}\n")
# Schema 3 without /settling is schema 2's layout.
for k in ('period', 'units'):
    del d.attrs[k]
d.attrs['queued'] = np.uint64(len(queue))
del d['pcg64']; del d['queue']
g = f.create_group('rng')
ds = g.create_dataset('state', data=np.frombuffer(text.encode(), dtype=np.uint8))
ds.attrs['units'] = '1'
f.attrs['schema_version'] = np.uint32(1)
f.close()

# Renew the seal (silo's user-block header: length and CRC-32 after 512 bytes).
data = open(dst, 'rb').read()
block = f"silo seal 1\nlength {len(data)}\ncrc32 {zlib.crc32(data[512:]) & 0xffffffff:08x}\n".encode()
with open(dst, 'r+b') as g:
    g.write(block + b'\0' * (512 - len(block)))
