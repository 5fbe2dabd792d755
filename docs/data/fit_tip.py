"""Local exponent m of ln Omega = a + m ln|tau_c - tau| over each tip scan.
usage: fit_tip.py DIR TAU_MAX [TAU_MIN]  (DIR holds max-X/ and min-X/ scan outputs)"""
import csv, math, sys, glob
def load(d):
    r=list(csv.DictReader(open(d+'/omega.csv')))
    out=[]
    for x in r:
        l=float(x['ln_omega'])
        if math.isfinite(l) and int(x['count'])>0:
            out.append((0.5*(float(x['tau_lo'])+float(x['tau_hi'])), l, float(x['ln_omega_se']), int(x['count'])))
    return out
def fit(pts, tc, side):
    # ln Omega = a + m ln x, x = distance to tc; weighted LS
    X=[math.log(abs(tc-t)) for t,_,_,_ in pts]; Y=[l for _,l,_,_ in pts]; W=[1/max(s,1e-3)**2 for _,_,s,_ in pts]
    sw=sum(W); mx=sum(w*x for w,x in zip(W,X))/sw; my=sum(w*y for w,y in zip(W,Y))/sw
    sxx=sum(w*(x-mx)**2 for w,x in zip(W,X)); sxy=sum(w*(x-mx)*(y-my) for w,x,y in zip(W,X,Y))
    m=sxy/sxx
    # unweighted scatter-based error
    res=[y-(my+m*(x-mx)) for x,y in zip(X,Y)]
    n=len(X); s2=sum(r*r for r in res)/max(n-2,1)
    xs=sum((x-mx)**2 for x in X)
    return m, math.sqrt(s2/xs) if xs>0 else float('nan'), n, min(abs(tc-t) for t,_,_,_ in pts), max(abs(tc-t) for t,_,_,_ in pts)
prefix=sys.argv[1]; tmax=float(sys.argv[2]); tmin=float(sys.argv[3]) if len(sys.argv)>3 else -tmax
for side,tc in [('max',tmax),('min',tmin)]:
    for d in sorted(glob.glob(prefix+'/'+side+'-*'), key=lambda s:-float(s.split('-')[-1])):
        pts=load(d)
        m,e,n,x0,x1=fit(pts, tc, side)
        print(f"{side} x in [{x0:.4g},{x1:.4g}] bins {n}: m = {m:.2f} +- {e:.2f}")
