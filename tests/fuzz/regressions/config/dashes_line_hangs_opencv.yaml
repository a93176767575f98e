----/kitt]
 
 
,
 