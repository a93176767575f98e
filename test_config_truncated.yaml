%YAML:1.0
window:
  mode: [fixed, 
