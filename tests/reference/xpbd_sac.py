"""An independent f64 model of STABILITY.md's finding 8, in numpy (not the engine's code).

A 162-node icosphere sac of radius 25 mm (480 edge springs, k2 = 672 N/m, b1 = 0.244
N s/m, 0.15 g per node, its lowest fifth pinned), every spring a compliant XPBD distance
constraint with XPBD damping, 6 substeps of a 20.3 ms frame, positions kicked by up to
1 um. Prints the largest node speed (m/s) at frames 10, 50, 100, 200 and 300.

    python3 tests/reference/xpbd_sac.py fw 1      # one forward Gauss-Seidel sweep: grows
    python3 tests/reference/xpbd_sac.py sym 1     # forward then backward: decays
    python3 tests/reference/xpbd_sac.py fw 2      # two forward sweeps: grows
    python3 tests/reference/xpbd_sac.py alt 2     # forward, backward (= sym 1)
    python3 tests/reference/xpbd_sac.py altsub 1  # direction alternating by substep: worse

Each run takes about two minutes (pure Python loops). Needs numpy.
"""
import numpy as np, sys
def icosphere(n):
    t=(1+5**.5)/2
    v=[(-1,t,0),(1,t,0),(-1,-t,0),(1,-t,0),(0,-1,t),(0,1,t),(0,-1,-t),(0,1,-t),(t,0,-1),(t,0,1),(-t,0,-1),(-t,0,1)]
    v=[np.array(p)/np.linalg.norm(p) for p in v]
    f=[(0,11,5),(0,5,1),(0,1,7),(0,7,10),(0,10,11),(1,5,9),(5,11,4),(11,10,2),(10,7,6),(7,1,8),(3,9,4),(3,4,2),(3,2,6),(3,6,8),(3,8,9),(4,9,5),(2,4,11),(6,2,10),(8,6,7),(9,8,1)]
    for _ in range(n):
        cache={}; nf=[]
        def mid(a,b):
            k=(min(a,b),max(a,b))
            if k not in cache:
                p=v[a]+v[b]; v.append(p/np.linalg.norm(p)); cache[k]=len(v)-1
            return cache[k]
        for a,b,c in f:
            ab,bc,ca=mid(a,b),mid(b,c),mid(c,a); nf+= [(a,ab,ca),(b,bc,ab),(c,ca,bc),(ab,bc,ca)]
        f=nf
    return np.array(v)*0.025, f
x0,f=icosphere(2)
edges=sorted({(min(a,b),max(a,b)) for t in f for a,b in ((t[0],t[1]),(t[1],t[2]),(t[2],t[0]))})
E=np.array(edges); n=len(x0)
m=1.5e-4; w=np.full(n,1/m)
z=x0[:,2]; cut=z.min()+0.2*(z.max()-z.min()); w[z<=cut]=0
k2=672.3; b1=0.244; h=0.020344/6
alpha=1/k2/h**2; gamma=(1/k2)*b1/h
L0=np.linalg.norm(x0[E[:,1]]-x0[E[:,0]],axis=1)
mode=sys.argv[1]; sweeps=int(sys.argv[2])
rng=np.random.default_rng(1)
x=x0+rng.uniform(-1e-6,1e-6,x0.shape)*(w[:,None]>0); v=np.zeros_like(x)
def sweep(order,x,xs,lam):
    for e in order:
        i,j=E[e]; d=x[j]-x[i]; l=np.linalg.norm(d); nn=d/l; C=l-L0[e]
        wsum=w[i]+w[j]
        if wsum==0: continue
        gdx=nn@((x[j]-xs[j])-(x[i]-xs[i]))
        dl=(-C-alpha*lam[e]-gamma*gdx)/((1+gamma)*wsum+alpha)
        lam[e]+=dl; x[i]-=w[i]*dl*nn; x[j]+=w[j]*dl*nn
fw=list(range(len(E))); bw=fw[::-1]
for frame in range(1,301):
    for s in range(6):
        xs=x.copy(); x=x+h*v; lam=np.zeros(len(E))
        for it in range(sweeps):
            if mode=='fw': sweep(fw,x,xs,lam)
            elif mode=='sym': sweep(fw,x,xs,lam); sweep(bw,x,xs,lam)
            elif mode=='alt': sweep(fw if it%2==0 else bw,x,xs,lam)
            elif mode=='altsub': sweep(fw if (frame*6+s)%2==0 else bw,x,xs,lam)
            else: sys.exit(f'unknown mode {mode!r}: fw, sym, alt or altsub')
        v=(x-xs)/h
    if frame in (10,50,100,200,300): print(mode,sweeps,frame,f"{np.abs(v).max():.2e}",flush=True)
