"""humotion.model"""
