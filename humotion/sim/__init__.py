"""humotion.sim"""
