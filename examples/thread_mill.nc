%
O0014 (THREAD MILLING: FOUR M10 x 1.5 INTERNAL THREADS, THEN A CIRCULAR POCKET)
(Written for chasles' G-code reader. Units mm, absolute, XY plane.)
(Holes on a 40 mm square about the program origin; the cutter centre runs)
(on a 3 mm radius helix, 1.5 mm per turn, three turns down each hole.)
(Work frame: origin at the top face; tool approach axis along -Z.)
N10 G21 G90 G17 G94 G40 G49 G80
N20 T1 M6 (thread mill)
N30 S12000 M3
N40 M8
N50 G0 Z5
(---- hole 1 at X-20 Y-20 ----)
N100 G0 X-20 Y-20
N110 G0 Z1
N120 G1 Z-0.5 F300
N130 G1 X-17 Y-20 F600
N140 G3 X-17 Y-20 I-3 J0 Z-5 P3 (three turns up the thread, 4.5 mm)
N150 G3 X-20 Y-17 R3 (quarter turn out)
N160 G1 X-20 Y-20
N170 G0 Z5
(---- hole 2 at X20 Y-20 ----)
N200 G0 X20 Y-20
N210 G0 Z1
N220 G1 Z-0.5 F300
N230 G1 X23 Y-20 F600
N240 G3 X23 Y-20 I-3 J0 Z-5 P3
N250 G3 X20 Y-17 R3
N260 G1 X20 Y-20
N270 G0 Z5
(---- hole 3 at X20 Y20: incremental moves ----)
N300 G0 X20 Y20
N310 G91 G0 Z-4
N320 G1 Z-1.5 F300
N330 G1 X3 F600
N340 G3 I-3 J0 Z-4.5 P3 (full turns: end = start in X and Y)
N350 G3 X-3 Y3 R3
N360 G1 Y-3
N370 G90 G0 Z5
(---- hole 4 at X-20 Y20: absolute arc centres ----)
N400 G0 X-20 Y20
N410 G0 Z1
N420 G1 Z-0.5 F300
N430 G1 X-17 Y20 F600
N440 G90.1 G3 X-17 Y20 I-20 J20 Z-5 P3
N450 G91.1
N460 G3 X-20 Y23 R3
N470 G1 X-20 Y20
N480 G0 Z5
(---- circular pocket at the origin: helical ramp, then rings ----)
N500 G0 X0 Y0
N510 G0 Z1
N520 G1 X2 Y0 F600
N530 G2 X2 Y0 I-2 J0 Z-0.5 P2 (helical ramp, clockwise: climb milling)
N540 G1 X4 Y0
N550 G2 X4 Y0 I-4 J0
N560 G1 X6 Y0
N570 G2 X6 Y0 I-6 J0
N580 G1 X8 Y0
N590 G2 X8 Y0 I-8 J0
N600 G2 X0 Y8 I-8 J0 (a quarter more)
N610 G1 X0 Y0
N620 G0 Z1
(---- a square contour with rounded corners around the holes ----)
N700 G0 X-26 Y-20
N710 G1 Z-0.5 F300
N720 G1 X-26 Y20 F900
N730 G2 X-20 Y26 R6
N740 G1 X20 Y26
N750 G2 X26 Y20 R6
N760 G1 X26 Y-20
N770 G2 X20 Y-26 R6
N780 G1 X-20 Y-26
N790 G2 X-26 Y-20 R6
N800 G0 Z5
(---- chamfer the holes: one turn each in G18 and G19 as a check of the planes ----)
N900 G0 X-20 Y-20
N910 G18 G1 Z0 F600
N920 G1 X-22
N930 G3 X-20 Z2 R2 (a quarter arc in the ZX plane)
N940 G19 G1 Y-22
N950 G2 Y-20 Z4 R2 (a quarter arc in the YZ plane)
N960 G17 G0 Z5
N970 G0 X0 Y0
N980 G0 Z0
M9
M5
M30
%
