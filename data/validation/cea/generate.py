import numpy as np, cea, sys
R=cea.R
# usage: generate.py OX FUEL PC_MPA OF [AREA_RATIO (default 6)]
ox,fu,pc,of=sys.argv[1],sys.argv[2],float(sys.argv[3]),float(sys.argv[4])
eps=float(sys.argv[5]) if len(sys.argv)>5 else 6.0
par = cea.Reactant("paraffin", formula={"C":32,"H":66}, enthalpy=-938.07, enthalpy_units="kJ/mol", temperature=298.15)
htpb = cea.Reactant("HTPB", formula={"C":7.3165,"H":10.3360,"O":0.1063}, enthalpy=5.021, enthalpy_units="kJ/mol", temperature=298.15)
fuel={"paraffin":par,"HTPB":htpb}[fu]
if ox=="H2O2-90":
    names=[cea.Reactant("H2O2(L)",temperature=298.15),cea.Reactant("H2O(L)",temperature=298.15),fuel]; ow=[0.9,0.1,0]; fw=[0,0,1.0]; T=[298.15]*3
else:
    names=[cea.Reactant("N2O",temperature=298.15) if ox=="N2O" else cea.Reactant("O2(L)",temperature=90.17),fuel]; ow=[1.0,0]; fw=[0,1.0]; T=[298.15 if ox=="N2O" else 90.17,298.15]
reac=cea.Mixture(names); prod=cea.Mixture(names, products_from_reactants=True)
w=reac.of_ratio_to_weights(np.array(ow),np.array(fw),of)
hc=reac.calc_property(cea.ENTHALPY,w,np.array(T))/R
out=[]
for kw in [{}, {"n_frz":1}]:
    s=cea.RocketSolver(prod,reactants=reac); sol=cea.RocketSolution(s)
    s.solve(sol,w,pc*10,supar=[eps],iac=True,hc=hc,**kw)
    out.append(sol)
e,f=out; n=e.num_pts-1
# Shifting failed: no row (exit 1). Frozen stopped (CEA stops a frozen expansion more than 50 K
# outside a condensed species' temperature interval): the row without isp_frozen, exit 2.
if not e.converged: sys.exit(1)
r=(pc,of,e.T[0],e.MW[0],e.gamma_s[0],e.c_star[n],e.Isp[n],e.Isp_vacuum[n],e.coefficient_of_thrust[n],e.P[n]/10)
row=[ox,fu]+["%.6g"%v for v in r]+(["%.6g"%f.Isp[n]] if f.converged else [""])
if eps!=6.0: row+=["%.6g"%eps,"%.6g"%e.T[n]]
print("ROW,"+",".join(row), flush=True)
if not f.converged: sys.exit(2)
