import re,sys,os
limit=int(sys.argv[1]) if len(sys.argv)>1 else 120
res=[]
for root,_,files in os.walk('src'):
    for f in files:
        if not f.endswith('.rs'): continue
        p=os.path.join(root,f); lines=open(p).read().split('\n')
        if f=='tests.rs': continue
        i=0; n=len(lines)
        while i<n:
            l=lines[i]
            if re.match(r'\s*#\[cfg\(test\)\]',l): break
            m=re.match(r'\s*(pub(\([a-z]+\))?\s+)?(const\s+)?(async\s+)?fn\s+(\w+)',l)
            if m:
                # find opening brace
                depth=0; started=False; j=i
                while j<n:
                    s=re.sub(r'"(\\.|[^"\\])*"','""',lines[j]); s=re.sub(r"'.'","''",s); s=s.split('//')[0]
                    for ch in s:
                        if ch=='{': depth+=1; started=True
                        elif ch=='}': depth-=1
                    if started and depth==0: break
                    if not started and s.rstrip().endswith(';'): break
                    j+=1
                if started and j-i+1>limit: res.append((j-i+1,p,m.group(5),i+1))
                i=j+1 if started else i+1
            else: i+=1
for r in sorted(res,reverse=True): print(*r)
print(len(res),'functions over',limit)
