# expect: 1:1: the file is empty
# rule: a file with only comments (an empty document)
