"""humotion.retarget"""
