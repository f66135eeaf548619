# Writes a small uint8 NRRD volume for the ParaView tests: a ball resting over a plate,
# 48^3 voxels, so that ParaView and Keylight both open it in well under a second.
#
#   python3 write_test_volume.py OUT.nrrd

import math
import sys

n = 48
data = bytearray(n * n * n)
for z in range(n):
    for y in range(n):
        for x in range(n):
            r = math.sqrt((x - 24) ** 2 + (y - 24) ** 2 + (z - 28) ** 2)
            data[x + n * (y + n * z)] = 255 if r < 12 else (180 if z < 8 else 0)
header = 'NRRD0004\ntype: uint8\ndimension: 3\nsizes: %d %d %d\nspacings: 1 1 1\nencoding: raw\n\n' % (n, n, n)
with open(sys.argv[1], 'wb') as f:
    f.write(header.encode() + bytes(data))
