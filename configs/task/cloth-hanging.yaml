id: cloth-hanging
options: {}
