id: cloth-hanging
