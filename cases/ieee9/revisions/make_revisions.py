#!/usr/bin/env python3
"""Writes the 9-bus case of ../ieee9.raw (RAW revision 33) in the record layouts of revisions
30, 31, 34 and 35: the same network, so every file solves to the same power flow
(server/src/io/raw_revision_tests.rs). Run from this folder: python3 make_revisions.py

Each file also carries a switched shunt at bus 5 with BINIT = 0 (no effect on the solution) in
its revision's layout; the 35 file nets 10 MW / 5 Mvar of distributed generation (DGENF = 1)
against a load raised by as much, and the 34 file has distributed generation switched off
(DGENF = 0), so both solve as the 33 file does.
"""

BUSES = [  # I, NAME, BASKV, IDE, VM, VA
    (1, "BUS 1", 16.5, 3, 1.04000, 0.0000), (2, "BUS 2", 18.0, 2, 1.02500, 9.2800),
    (3, "BUS 3", 13.8, 2, 1.02500, 4.6648), (4, "BUS 4", 230.0, 1, 1.02579, -2.2168),
    (5, "BUS 5", 230.0, 1, 0.99563, -3.9888), (6, "BUS 6", 230.0, 1, 1.01265, -3.6874),
    (7, "BUS 7", 230.0, 1, 1.02577, 3.7197), (8, "BUS 8", 230.0, 1, 1.01588, 0.7275),
    (9, "BUS 9", 230.0, 1, 1.03235, 1.9667),
]
LOADS = [(5, 125.0, 50.0), (6, 90.0, 30.0), (8, 100.0, 35.0)]
GENS = [  # I, PG, QG, QT, QB, VS, MBASE, ZX, PT
    (1, 71.641, 27.046, 247.5, -247.5, 1.04, 247.5, 0.1053, 247.5),
    (2, 163.0, 6.654, 192.0, -192.0, 1.025, 192.0, 0.161, 192.0),
    (3, 85.0, -10.86, 128.0, -128.0, 1.025, 128.0, 0.1624, 128.0),
]
LINES = [(4, 5, 0.01, 0.085, 0.176), (4, 6, 0.017, 0.092, 0.158), (5, 7, 0.032, 0.161, 0.306),
         (6, 9, 0.039, 0.17, 0.358), (7, 8, 0.0085, 0.072, 0.149), (8, 9, 0.0119, 0.1008, 0.209)]
XFMRS = [(1, 4, 0.0576, 16.5, "T1-4"), (2, 7, 0.0625, 18.0, "T2-7"), (3, 9, 0.0586, 13.8, "T3-9")]
OWN = "1,1.0000,0,1.0000,0,1.0000,0,1.0000"


def write(rev):
    o = []
    if rev >= 34:
        o.append("@!IC,SBASE,REV,XFRRAT,NXFRAT,BASFRQ")
    o.append(f"0,   100.00, {rev}, 0, 0, 60.00     / PSS(R)E-{rev} RAW  WSCC 9-bus, written from ieee9.raw")
    o.append("WSCC 3-MACHINE 9-BUS SYSTEM  ANDERSON-FOUAD FIG 2.18 AND TABLE 2.1  100 MVA  60 HZ")
    o.append(f"REVISION {rev} LAYOUT OF cases/ieee9/ieee9.raw")
    if rev >= 34:
        o += ["GENERAL, THRSHZ=0.0001, PQBRAK=0.7, BLOWUP=5.0, MaxIsolLvls=4, CAMaxReptSln=20, ChkDupCntLbl=0",
              "GAUSS, ITMX=100, ACCP=1.6, ACCQ=1.6, ACCM=1.0, TOL=0.0001",
              "NEWTON, ITMXN=20, ACCN=1.0, TOLN=0.1, VCTOLQ=0.1, VCTOLV=0.00001, DVLIM=0.99, NDVFCT=0.99",
              "ADJUST, ADJTHR=0.005, ACCTAP=1.0, TAPLIM=0.05, SWVBND=100.0, MXTPSS=99, MXSWIM=10",
              "TYSL, ITMXTY=20, ACCTY=1.0, TOLTY=0.00001",
              "SOLVER, FDNS, ACTAPS=0, AREAIN=0, PHSHFT=0, DCTAPS=1, SWSHNT=1, FLATST=0, VARLIM=99, NONDIV=0",
              'RATING, 1, "RATE1 ", "RATING SET 1                    "',
              "0 / END OF SYSTEM-WIDE DATA, BEGIN BUS DATA",
              "@! I, 'NAME', BASKV, IDE, AREA, ZONE, OWNER, VM, VA, NVHI, NVLO, EVHI, EVLO"]
    for i, name, kv, ide, vm, va in BUSES:
        if rev == 30:  # I, NAME, BASKV, IDE, GL, BL, AREA, ZONE, VM, VA, OWNER
            o.append(f"{i:6},'{name}', {kv:8.4f},{ide},   0.000,   0.000,   1,   1,{vm:.5f},{va:9.4f},   1")
        elif rev == 31:  # I, NAME, BASKV, IDE, AREA, ZONE, OWNER, VM, VA
            o.append(f"{i:6},'{name}', {kv:8.4f},{ide},   1,   1,   1,{vm:.5f},{va:9.4f}")
        else:
            o.append(f"{i:6},'{name}', {kv:8.4f},{ide},   1,   1,   1,{vm:.5f},{va:9.4f},1.10000,0.90000,1.10000,0.90000")
    o.append("0 / END OF BUS DATA, BEGIN LOAD DATA")
    for i, pl, ql in LOADS:
        base = f"{i:6},'1 ',1,   1,   1,"
        if rev <= 31:  # ... YQ, OWNER
            o.append(base + f"{pl:10.3f},{ql:10.3f},     0.000,     0.000,     0.000,     0.000,   1")
        elif rev == 34:  # ... OWNER, SCALE, INTRPT, DGENP, DGENQ, DGENF (DG off: no effect)
            o.append(base + f"{pl:10.3f},{ql:10.3f},     0.000,     0.000,     0.000,     0.000,   1,1,0,  20.000,  10.000,0")
        else:  # 35: ... DGENP, DGENQ, DGENF, LOADTYPE; DG in service nets against PL, QL
            dg = (10.0, 5.0) if i == 5 else (0.0, 0.0)
            o.append(base + f"{pl + dg[0]:10.3f},{ql + dg[1]:10.3f},     0.000,     0.000,     0.000,     0.000,   1,1,0,"
                     f"{dg[0]:8.3f},{dg[1]:8.3f},{1 if i == 5 else 0},'            '")
    if rev == 30:
        o.append("0 / END OF LOAD DATA, BEGIN GENERATOR DATA")
    else:
        o.append("0 / END OF LOAD DATA, BEGIN FIXED SHUNT DATA")
        o.append("0 / END OF FIXED SHUNT DATA, BEGIN GENERATOR DATA")
    for i, pg, qg, qt, qb, vs, mbase, zx, pt in GENS:
        head = f"{i:6},'1 ',{pg:10.3f},{qg:10.3f},{qt:10.3f},{qb:10.3f},{vs:.5f},     0,"
        tail = f" 0.00000E+0, {zx:.5E}, 0.00000E+0, 0.00000E+0,1.00000,1,  100.0,{pt:10.3f},     0.000,"
        if rev == 30:  # no WMOD, WPF
            o.append(head + f"{mbase:10.3f}," + tail + "   " + OWN)
        elif rev <= 33 or rev == 34:
            extra = ",0, 1.0000" + (",     0" if rev == 34 else "")  # 34 appends NREG
            o.append(head + f"{mbase:10.3f}," + tail + "   " + OWN + extra)
        else:  # 35: NREG after IREG, BASLOD after PB
            o.append(head + f"     0,{mbase:10.3f}," + tail + "0,   " + OWN + ",0, 1.0000")
    o.append("0 / END OF GENERATOR DATA, BEGIN BRANCH DATA")
    for i, j, r, x, b in LINES:
        if rev <= 33:  # I, J, CKT, R, X, B, RATEA, RATEB, RATEC, GI, BI, GJ, BJ, ST, (MET,) LEN, O1, F1...
            met = "" if rev == 30 else "1,"
            o.append(f"{i:6},{j:6},'1 ', {r:.5E}, {x:.5E},{b:10.5f},    0.00,    0.00,    0.00,  0.00000,  0.00000,  0.00000,  0.00000,1,{met}   0.00,   {OWN}")
        else:  # I, J, CKT, R, X, B, 'NAME', RATE1..RATE12, GI, BI, GJ, BJ, ST, MET, LEN, O1, F1...
            rates = ",".join(["   0.00"] * 12)
            o.append(f"{i:6},{j:6},'1 ', {r:.5E}, {x:.5E},{b:10.5f},'LINE {i}-{j}    ',{rates},  0.00000,  0.00000,  0.00000,  0.00000,1,1,   0.00,   {OWN}")
    if rev >= 34:
        o.append("0 / END OF BRANCH DATA, BEGIN SYSTEM SWITCHING DEVICE DATA")
        o.append("0 / END OF SYSTEM SWITCHING DEVICE DATA, BEGIN TRANSFORMER DATA")
    else:
        o.append("0 / END OF BRANCH DATA, BEGIN TRANSFORMER DATA")
    for i, j, x, kv, name in XFMRS:
        l1 = f"{i:6},{j:6},     0,'1 ',1,1,1, 0.00000E+0, 0.00000E+0,2,'{name:12}',1,   {OWN}"
        if rev >= 33:
            l1 += ",'            '"
        if rev >= 35:
            l1 += ",0"  # ZCOD
        o.append(l1)
        o.append(f" 0.00000E+0, {x:.5E},   100.00")
        if rev <= 33:
            l3 = f"1.000000,{kv:7.3f},   0.000,    0.00,    0.00,    0.00,0,     0,1.100000,0.900000,1.100000,0.900000,  33, 0, 0.00000, 0.00000"
            if rev >= 33:
                l3 += ",  0.000"
        else:
            rates = ",".join(["   0.00"] * 12)
            l3 = f"1.000000,{kv:7.3f},   0.000,{rates},0,     0,"
            if rev == 35:
                l3 += "     0,"  # NOD1 before RMA1
            l3 += "1.100000,0.900000,1.100000,0.900000,  33, 0, 0.00000, 0.00000,  0.000"
            if rev == 34:
                l3 += ",     0"  # NOD1 appended
        o.append(l3)
        o.append("1.000000,230.000")
    o.append("0 / END OF TRANSFORMER DATA, BEGIN AREA DATA")
    o.append("     1,     1,     0.000,    10.000,'WSCC9       '")
    o.append("0 / END OF AREA DATA, BEGIN TWO-TERMINAL DC DATA")
    o.append("0 / END OF TWO-TERMINAL DC DATA, BEGIN VOLTAGE SOURCE CONVERTER DATA")
    if rev == 30:
        o.append("0 / END OF VOLTAGE SOURCE CONVERTER DATA, BEGIN SWITCHED SHUNT DATA")
        o.append("     5,0,1.05000,0.95000,     0,100.0,'            ',    0.00,   1,   10.00")
        o.append("0 / END OF SWITCHED SHUNT DATA, BEGIN IMPEDANCE CORRECTION DATA")
    else:
        o.append("0 / END OF VOLTAGE SOURCE CONVERTER DATA, BEGIN IMPEDANCE CORRECTION DATA")
    o.append("0 / END OF IMPEDANCE CORRECTION DATA, BEGIN MULTI-TERMINAL DC DATA")
    o.append("0 / END OF MULTI-TERMINAL DC DATA, BEGIN MULTI-SECTION LINE DATA")
    o.append("0 / END OF MULTI-SECTION LINE DATA, BEGIN ZONE DATA")
    o.append("     1,'WSCC9       '")
    o.append("0 / END OF ZONE DATA, BEGIN INTER-AREA TRANSFER DATA")
    o.append("0 / END OF INTER-AREA TRANSFER DATA, BEGIN OWNER DATA")
    o.append("     1,'WSCC9       '")
    if rev == 30:
        o.append("0 / END OF OWNER DATA, BEGIN FACTS CONTROL DEVICE DATA")
        o.append("0 / END OF FACTS CONTROL DEVICE DATA")
    else:
        o.append("0 / END OF OWNER DATA, BEGIN FACTS CONTROL DEVICE DATA")
        o.append("0 / END OF FACTS CONTROL DEVICE DATA, BEGIN SWITCHED SHUNT DATA")
        if rev == 31:  # I, MODSW, VSWHI, VSWLO, SWREM, RMPCT, 'RMIDNT', BINIT, N1, B1
            o.append("     5,0,1.05000,0.95000,     0,100.0,'            ',    0.00,   1,   10.00")
        elif rev == 34:  # v33 layout, NREG appended after the blocks
            o.append("     5,0,0,1,1.05000,0.95000,     0,100.0,'            ',    0.00,   1,   10.00,0")
        else:  # 35: I, ID, MODSW, ADJM, STAT, VSWHI, VSWLO, SWREG, NREG, RMPCT, 'RMIDNT', BINIT, S1, N1, B1
            o.append("     5,'1 ',0,0,1,1.05000,0.95000,     0,     0,100.0,'            ',    0.00,1,   1,   10.00")
        if rev == 31:
            o.append("0 / END OF SWITCHED SHUNT DATA")
        else:
            o.append("0 / END OF SWITCHED SHUNT DATA, BEGIN GNE DEVICE DATA")
            o.append("0 / END OF GNE DEVICE DATA, BEGIN INDUCTION MACHINE DATA")
            o.append("0 / END OF INDUCTION MACHINE DATA, BEGIN SUBSTATION DATA")
            o.append("0 / END OF SUBSTATION DATA")
    o.append("Q")
    with open(f"ieee9_v{rev}.raw", "w") as f:
        f.write("\n".join(o) + "\n")


for rev in (30, 31, 34, 35):
    write(rev)
