G21 G90 (test/model/test_outputs.py: an accelerating X at step 40)
G1 X4 F3000
